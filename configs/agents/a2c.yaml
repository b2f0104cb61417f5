# A2C (stable-baselines3) for the five scenarios, in rl-zoo3's format (one entry per env id
# sharing the anchor &a2c; see ppo.yaml): `bot train --algo a2c` and `python -m rl_zoo3.train
# --algo a2c --env bot_env/Scenario1-v0 --gym-packages bot_env -conf configs/agents/a2c.yaml`.
# n_timesteps: PPO's budget (A2C's own was not measured).
bot_env/Scenario1-v0: &a2c
  n_timesteps: 300000
  policy: MlpPolicy
  n_envs: 8
  normalize: true
  learning_rate: 0.0007
  n_steps: 8
  gamma: 0.99
  gae_lambda: 1.0
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], activation_fn=nn.Tanh)"
bot_env/Scenario2-v0: *a2c
bot_env/Scenario3-v0: *a2c
bot_env/Scenario4-v0: *a2c
bot_env/Scenario5-v0: *a2c
default: *a2c               # any other env id
