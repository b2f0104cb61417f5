# The converged-campaign hyperparameters of maskable_ppo (issue 12), in rl-zoo3's format: one entry
# per env id sharing the anchor &maskable_ppo. Read by
#   python scripts/train_baselines.py --config-dir configs/agents/converged --timesteps 3000000
# (and by bot train --config). learning_rate, gamma, gae_lambda, ent_coef, clip_range and
# max_grad_norm are the best trial of the MaskablePPO Optuna study on scenario 1
# (docs/tuning/maskable_ppo/bot_env_Scenario1-v0/best.yaml, trial 30: 69.55 dB/step after
# 3e5 steps); PPO takes the same values (it was not tuned on its own). The study's
# batch_size 128 x n_epochs 20 over rollouts of 64 x 128 is replaced by 64 envs x 256 steps,
# batch 1024, 10 epochs: 16x fewer gradient steps per sample, which makes 3e6 steps affordable
# on 2 cores (scenario 1: 12k steps/s end to end, evaluations included). On scenario 1, seed 0,
# 5e5 steps: 70.2 dB/step with these values against 72.7 with SB3's defaults at the same batch
# (docs/rl.md, "The converged campaign"). Held-out evaluation: 50 episodes (seeds
# 1 000 000 + seed, disjoint from training and from the comparison's 5000-5099) every 1e5 steps.
bot_env/Scenario1-v0: &maskable_ppo
  n_timesteps: 3000000
  policy: MlpPolicy
  n_envs: 64
  normalize: true
  learning_rate: 0.0009243021996033619
  n_steps: 256              # per env: 16384 steps per update
  batch_size: 1024
  n_epochs: 10
  gamma: 0.9643577415812616
  gae_lambda: 0.9971306093284004
  ent_coef: 0.0015195239751829843
  clip_range: 0.4
  max_grad_norm: 0.7123497692378754
  policy_kwargs: "dict(net_arch=[64, 64], activation_fn=nn.Tanh)"
bot_env/Scenario2-v0: *maskable_ppo
bot_env/Scenario3-v0: *maskable_ppo
bot_env/Scenario4-v0: *maskable_ppo
bot_env/Scenario5-v0: *maskable_ppo
default: *maskable_ppo
# bot train's own options (rl-zoo3 takes them on its command line, --vec-env, --eval-freq and
# --eval-episodes, and never reads this section: it reads only its env's entry): the native
# vector env; a held-out evaluation every 1e5 steps of 50 episodes, and of 200 for scenario 5,
# whose costs spread far more between episodes (being heard costs up to 90 dB)
bot_train:
  default: &bot_train
    vec: native
    eval_freq: 100000
    eval_episodes: 50
  bot_env/Scenario5-v0:
    <<: *bot_train
    eval_episodes: 200
