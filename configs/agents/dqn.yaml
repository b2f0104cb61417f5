# DQN (stable-baselines3), zoo style (see ppo.yaml for the run keys).
# Run settings (n_envs 8, VecNormalize on, an evaluation every 10 000 steps on 10 held-out
# episodes, the MLP policy) default to agents/rl/hyperparameters.py RUN_DEFAULTS; set any of
# n_envs, normalize, eval_freq, eval_episodes, policy here to override it.
default:
  learning_rate: 0.0005
  buffer_size: 100000
  learning_starts: 2000
  batch_size: 64
  train_freq: 4
  gradient_steps: 1
  target_update_interval: 2000
  exploration_fraction: 0.2
  exploration_final_eps: 0.05
  gamma: 0.99
  policy_kwargs: {net_arch: [64, 64]}
