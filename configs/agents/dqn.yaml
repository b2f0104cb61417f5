# DQN (stable-baselines3), zoo style (see ppo.yaml for the run keys).
default:
  n_envs: 8
  normalize: true
  eval_freq: 10000
  eval_episodes: 10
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
