# Tuned maskable_ppo hyperparameters for bot_env/Scenario1-v0: trial 30 of the
# Optuna study 'maskable_ppo:bot_env/Scenario1-v0:seed0' (study.db next to this file):
# 15 complete and 15 pruned trials of 300000 training steps, seed 0.
# Held-out mean cost of the final policy: 69.546 dB/step over 50 episodes
# (seeds 1000000-1000049).
# Use: bot train --algo maskable_ppo --env bot_env/Scenario1-v0 --config <this file> ...
bot_env/Scenario1-v0:
  n_envs: 64
  vec: native
  learning_rate: 0.0009243021996033619
  n_steps: 128
  batch_size: 128
  n_epochs: 20
  gamma: 0.9643577415812616
  gae_lambda: 0.9971306093284004
  ent_coef: 0.0015195239751829843
  clip_range: 0.4
  max_grad_norm: 0.7123497692378754
  policy_kwargs:
    net_arch: [64, 64]
    activation_fn: tanh
