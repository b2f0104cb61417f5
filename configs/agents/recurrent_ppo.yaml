# RecurrentPPO (sb3-contrib) for the partially observed scenarios, in rl-zoo3's format (one
# entry per env id sharing the anchor &recurrent_ppo; see ppo.yaml). rl-zoo3 calls it ppo_lstm:
#   python -m rl_zoo3.train --algo ppo_lstm --env bot_env/Scenario3-v0 --gym-packages bot_env \
#     -conf configs/agents/recurrent_ppo.yaml
# Measured on 2 cores (issue #5): the library defaults were about 30x slower than n_steps 256,
# 8 envs, 4 epochs, LSTM 64. n_timesteps: PPO's budget (RecurrentPPO's own was not measured).
bot_env/Scenario1-v0: &recurrent_ppo
  n_timesteps: 300000
  policy: MlpLstmPolicy
  n_envs: 8
  normalize: true
  learning_rate: 0.0003
  n_steps: 256
  batch_size: 256
  n_epochs: 4
  gamma: 0.99
  gae_lambda: 0.95
  policy_kwargs: "dict(lstm_hidden_size=64, net_arch=[64])"
bot_env/Scenario2-v0: *recurrent_ppo
bot_env/Scenario3-v0: *recurrent_ppo
bot_env/Scenario4-v0: *recurrent_ppo
bot_env/Scenario5-v0: *recurrent_ppo
default: *recurrent_ppo     # any other env id
