# The converged-campaign hyperparameters of DQN (issue 12), in rl-zoo3's format (one entry per
# env id sharing the anchor &dqn). Read by
#   python scripts/train_baselines.py --config-dir configs/agents/converged --algos dqn \
#     --timesteps 3000000
# DQN's own values of configs/agents/dqn.yaml (it was not tuned) on the native vector env:
# 64 envs instead of 8, with train_freq 1 and gradient_steps 2 so that it still takes one
# gradient step of 64 transitions per 32 collected (as 8 envs x train_freq 4 x 1 step did);
# SB3 counts target_update_interval in env steps over all envs, so it is unchanged. Held-out
# evaluation: 50 episodes every 1e5 steps, as for PPO and MaskablePPO.
bot_env/Scenario1-v0: &dqn
  n_timesteps: 3000000
  policy: MlpPolicy
  n_envs: 64
  normalize: true
  learning_rate: 0.0005
  buffer_size: 100000
  learning_starts: 2000
  batch_size: 64
  train_freq: 1
  gradient_steps: 2
  target_update_interval: 2000
  exploration_fraction: 0.2
  exploration_final_eps: 0.05
  gamma: 0.99
  policy_kwargs: "dict(net_arch=[64, 64])"
bot_env/Scenario2-v0: *dqn
bot_env/Scenario3-v0: *dqn
bot_env/Scenario4-v0: *dqn
bot_env/Scenario5-v0: *dqn
default: *dqn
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
