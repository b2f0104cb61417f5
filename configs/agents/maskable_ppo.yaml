# MaskablePPO (sb3-contrib), which takes the env's action_masks(), for the five scenarios, in
# rl-zoo3's format (one entry per env id sharing the anchor &maskable_ppo; see ppo.yaml).
# rl-zoo3 (2.9) has no MaskablePPO: `bot train --algo maskable_ppo` (or ppo_mask) trains this
# file with masks; rl-zoo3's `--algo ppo -conf` of it trains plain PPO on the same values
# (docs/rl_researchers.md). Measured on 2 cores (issue #5): DummyVecEnv with 8 envs and one
# torch thread; VecNormalize on observations and rewards. n_timesteps: the budget of
# docs/rl.md, "Training budget and learning curves".
bot_env/Scenario1-v0: &maskable_ppo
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
bot_env/Scenario2-v0: *maskable_ppo
bot_env/Scenario3-v0: *maskable_ppo
bot_env/Scenario4-v0: *maskable_ppo
bot_env/Scenario5-v0: *maskable_ppo
default: *maskable_ppo      # any other env id
