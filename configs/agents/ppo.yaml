# PPO (stable-baselines3), keyed by env id with a `default:` (rl-zoo style), parsed by
# yaml.safe_load. Run keys (not passed to the algorithm): n_envs, normalize, eval_freq,
# eval_episodes, policy. Measured on 2 cores (issue #5): DummyVecEnv with 8 envs and one torch
# thread; VecNormalize on observations and rewards.
default:
  n_envs: 8
  normalize: true
  eval_freq: 10000          # steps between evaluations on held-out seeds
  eval_episodes: 10
  learning_rate: 0.0003
  n_steps: 256              # per env: 2048 steps per update
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], activation_fn: tanh}
