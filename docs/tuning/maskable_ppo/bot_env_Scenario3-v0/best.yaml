# Tuned maskable_ppo hyperparameters for bot_env/Scenario3-v0: trial 18 of the
# Optuna study 'maskable_ppo:bot_env/Scenario3-v0:seed0' (study.db next to this file):
# 18 complete and 12 pruned trials of 300000 training steps, seed 0.
# Held-out mean cost of the final policy: 73.731 dB/step over 50 episodes
# (seeds 1000000-1000049).
# Use: bot train --algo maskable_ppo --env bot_env/Scenario3-v0 --config <this file> ...
bot_env/Scenario3-v0:
  n_timesteps: 300000
  n_envs: 64
  normalize: true
  policy: MlpPolicy
  vec: native
  learning_rate: 0.00012218680864045582
  n_steps: 16
  batch_size: 64
  n_epochs: 3
  gamma: 0.9887289330150726
  gae_lambda: 0.9739384277964911
  ent_coef: 0.01939174118263839
  clip_range: 0.1
  max_grad_norm: 1.100350340059064
  policy_kwargs:
    net_arch: [256, 256]
    activation_fn: tanh
