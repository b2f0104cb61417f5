# PPO (stable-baselines3) for the five scenarios, in rl-zoo3's format: one entry per env id,
# sharing the first one's values through the YAML anchor &ppo. Read by `bot train` and by
#   python -m rl_zoo3.train --algo ppo --env bot_env/Scenario3-v0 --gym-packages bot_env \
#     -conf configs/agents/ppo.yaml
# (docs/rl_researchers.md). Measured on 2 cores (issue #5): DummyVecEnv with 8 envs and one
# torch thread; VecNormalize on observations and rewards. n_timesteps: the budget of
# docs/rl.md, "Training budget and learning curves". bot train's own options (an evaluation
# every 10 000 steps on 10 held-out episodes, the training vector env) are on its command line
# (--eval-freq, --eval-episodes, --vec-env), as in rl-zoo3.
bot_env/Scenario1-v0: &ppo
  n_timesteps: 300000
  policy: MlpPolicy
  n_envs: 8
  normalize: true
  learning_rate: 0.0003
  n_steps: 256              # per env: 2048 steps per update
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], activation_fn=nn.Tanh)"
bot_env/Scenario2-v0: *ppo
bot_env/Scenario3-v0: *ppo
bot_env/Scenario4-v0: *ppo
bot_env/Scenario5-v0: *ppo
default: *ppo               # any other env id (rl-zoo3 reads it too)
