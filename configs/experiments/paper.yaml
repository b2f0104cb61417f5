# The comparison of the reference paper's four scenarios and scenario 5: every agent on common seeds
# (`bot compare --config configs/experiments/paper.yaml --out DIR`; `--quick` for a smoke run).
# Parsed by agents/experiments/experiment.py with yaml.safe_load; unknown keys are errors.

# Env ids ("all" = the paper's four scenarios), each with its shipped config; scenario 5 is
# scenario 4 where the target's sonar can hear the carrier (docs/scenarios.md).
envs:
  - bot_env/Scenario1-v0
  - bot_env/Scenario2-v0
  - bot_env/Scenario3-v0
  - bot_env/Scenario4-v0
  - bot_env/Scenario5-v0

# Agents by name or as {name: ..., option: value, label: ...} (agents/registry.py: AGENTS and
# PRESETS). `oracle` is privileged: it knows the episode's true future target path and is only
# a lower bound on any causal policy's cost.
# mdp is the planner's default (open-loop feedback over the whole mission); mdp_paper is the
# paper's Algorithms 3-4 as written; open_loop the best open-loop plan, committed once (no
# feedback); rollout_bfd one-step lookahead over best fixed depth. The quantized window DP
# without a terminal value (mdp_window, the default until the planner saw the whole mission)
# is a study of its own: configs/experiments/window_study.yaml (docs/benchmarks.md).
agents:
  - no_control
  - random
  - greedy
  - best_fixed_depth
  - ce_mpc
  - open_loop
  - {name: rollout, base: best_fixed_depth, label: rollout_bfd}
  - mdp_paper
  - mdp
  - oracle

# Trained RL policies: every model of these algorithms for the env in <models>/manifest.json
# (3 training seeds each, scripts/train_baselines.py). An algorithm's cost on an episode is
# the mean over its models, so it stays paired with the other agents' episodes.
rl:
  models: models            # relative to the current directory (docs/rl.md: the campaign)
  algos: [ppo, dqn, maskable_ppo, maskable_ppo_planner]

# Episode i uses env seed and agent seed `seed + i` for every agent (common random numbers).
# 5000+ is disjoint from the RL training seeds (0..63 at the first reset: 64 envs) and from
# their evaluation seeds (1_000_000 + seed).
seed: 5000
episodes: 100               # per (scenario, agent)
quick_episodes: 5           # with --quick

reference: mdp              # paired differences and tests against this agent
also_against: [open_loop]   # and every agent paired against these (open_loop: the value of feedback)

media:
  agent: mdp                # the agent drawn in the episode figures and animations
  seed: 5000
  animations: true          # one GIF per scenario (bot render)
  fps: 2
  every: 2                  # draw every n-th recorded time (and the last)
  colors: 32                # GIF palette size (S1 at every 1 with 48 colours: 790 KB; this: 400 KB)
