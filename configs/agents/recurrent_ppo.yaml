# RecurrentPPO (sb3-contrib) for the partially observed scenarios, zoo style (see ppo.yaml).
# Measured on 2 cores (issue #5): the library defaults were about 30x slower than
# n_steps 256, 8 envs, 4 epochs, LSTM 64.
# Run settings (n_envs 8, VecNormalize on, an evaluation every 10 000 steps on 10 held-out
# episodes, the MLP policy) default to agents/rl/hyperparameters.py RUN_DEFAULTS; set any of
# n_envs, normalize, eval_freq, eval_episodes, policy here to override it.
default:
  learning_rate: 0.0003
  n_steps: 256
  batch_size: 256
  n_epochs: 4
  gamma: 0.99
  gae_lambda: 0.95
  policy_kwargs: {lstm_hidden_size: 64, net_arch: [64]}
