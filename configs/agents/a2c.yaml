# A2C (stable-baselines3), zoo style (see ppo.yaml for the run keys).
# Run settings (n_envs 8, VecNormalize on, an evaluation every 10 000 steps on 10 held-out
# episodes, the MLP policy) default to agents/rl/hyperparameters.py RUN_DEFAULTS; set any of
# n_envs, normalize, eval_freq, eval_episodes, policy here to override it.
default:
  learning_rate: 0.0007
  n_steps: 8
  gamma: 0.99
  gae_lambda: 1.0
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], activation_fn: tanh}
