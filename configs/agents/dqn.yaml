# DQN (stable-baselines3) for the five scenarios, in rl-zoo3's format (one entry per env id
# sharing the anchor &dqn; see ppo.yaml): `bot train --algo dqn` and `python -m rl_zoo3.train
# --algo dqn --env bot_env/Scenario1-v0 --gym-packages bot_env -conf configs/agents/dqn.yaml`.
# n_timesteps: the budget of docs/rl.md, "Training budget and learning curves".
bot_env/Scenario1-v0: &dqn
  n_timesteps: 1000000
  policy: MlpPolicy
  n_envs: 8
  normalize: true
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
  policy_kwargs: "dict(net_arch=[64, 64])"
bot_env/Scenario2-v0: *dqn
bot_env/Scenario3-v0: *dqn
bot_env/Scenario4-v0: *dqn
bot_env/Scenario5-v0: *dqn
default: *dqn               # any other env id
