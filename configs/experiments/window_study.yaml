# A study, not the headline table: what the quantized window DP (the paper's 5-step horizon
# splitting with cell-averaged costs, `mdp_window`) loses against the whole-mission planner (`mdp`)
# and the paper's Algorithms 3-4 as written (`mdp_paper`), on the headline's seeds.
#   bot compare --config window_study --out out/window_study
# (docs/benchmarks.md, "The window planner": its table and run time). It left the headline
# experiment (paper.yaml) because it answers this question only and cost most of that run's time.
# Parsed by agents/experiments/experiment.py like paper.yaml (which explains every key).

envs:
  - bot_env/Scenario1-v0
  - bot_env/Scenario2-v0
  - bot_env/Scenario3-v0
  - bot_env/Scenario4-v0
  - bot_env/Scenario5-v0

agents:
  - open_loop
  - mdp_paper
  - mdp_window
  - mdp
  - oracle

seed: 5000                  # the headline's seeds: its mdp, mdp_paper, open_loop and oracle rows
episodes: 100               # are these episodes (common random numbers)
quick_episodes: 5

reference: mdp
also_against: [open_loop]

media:
  agent: mdp_window
  seed: 5000
  animations: false
