# MaskablePPO (sb3-contrib), which uses the env's action_masks(); keyed by env id with a `default:`
# (rl-zoo style), parsed by yaml.safe_load. Run keys (not passed to the algorithm): n_envs,
# normalize, eval_freq, eval_episodes, policy. Measured on 2 cores (issue #5): DummyVecEnv with
# 8 envs and one torch thread; VecNormalize on observations and rewards.
# Run settings (n_envs 8, VecNormalize on, an evaluation every 10 000 steps on 10 held-out
# episodes, the MLP policy) default to agents/rl/hyperparameters.py RUN_DEFAULTS; set any of
# n_envs, normalize, eval_freq, eval_episodes, policy here to override it.
default:
  learning_rate: 0.0003
  n_steps: 256              # per env: 2048 steps per update
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], activation_fn: tanh}
