# A2C (stable-baselines3), zoo style (see ppo.yaml for the run keys).
default:
  n_envs: 8
  normalize: true
  eval_freq: 10000
  eval_episodes: 10
  learning_rate: 0.0007
  n_steps: 8
  gamma: 0.99
  gae_lambda: 1.0
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], activation_fn: tanh}
