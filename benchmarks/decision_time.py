"""Decision time per episode of the planning agents (what dominates ``make compare``).

    python benchmarks/decision_time.py                          # defaults below
    python benchmarks/decision_time.py --env bot_env/Scenario3-v0 --agent mdp --episodes 3
    git worktree add /tmp/before REV && python benchmarks/decision_time.py --baseline /tmp/before

For each (scenario, agent): one warm-up episode (seed 4999: numba compiles, fields load), then
``--episodes`` episodes on the comparison's seeds (5000, 5001, ...; agent seed = env seed, as
``bot compare`` runs them). A row gives the decision time per episode (the sum over the
episode's decisions of the agent's ``reset`` and ``act``, ``EpisodeResult.decision_total_s``:
what the report's ``compute_per_episode_s`` averages), and the episodes' mean cost.

``--baseline DIR`` measures another code tree (an earlier commit's worktree) in the same run:
each scenario in a fresh process of that tree and of this one, alternately
(``PYTHONPATH=DIR``), and the table gives both times, their ratio (after / before) and whether
the episodes' costs are the same floats (a speed-up that changes no decision says ``same``).
``--json`` writes ``{"meta": {...}, "rows": [...]}`` (``benchmarks/common.py``).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import warnings
from pathlib import Path

import numpy as np
from common import run_in_tree, write_json

import bot_env

AGENTS = ("mdp", "mdp_paper", "open_loop", "rollout_bfd", "ce_mpc", "oracle")
SPECS = {"rollout_bfd": {"name": "rollout", "base": "best_fixed_depth"}}
FIRST_SEED = 5000


def measure(env_id: str, agents: list[str], episodes: int) -> list[dict]:
    """Rows of one scenario measured in this process."""
    import gymnasium as gym

    from agents.experiments.evaluation import run_episode
    from agents.registry import make_agent

    env = gym.make(env_id)
    rows = []
    for name in agents:
        spec = SPECS.get(name, name)
        run_episode(env, make_agent(spec, env, seed=FIRST_SEED - 1), FIRST_SEED - 1, env_id)
        results = [
            run_episode(env, make_agent(spec, env, seed=s), s, env_id)
            for s in range(FIRST_SEED, FIRST_SEED + episodes)
        ]
        times = np.array([r.decision_total_s for r in results])
        rows.append(
            dict(
                env=env_id,
                agent=name,
                episodes=episodes,
                decision_s_per_episode=float(times.mean()),
                decision_s_max=float(times.max()),
                costs=[r.mean_cost for r in results],
            )
        )
        print(f"{env_id:22s} {name:12s} {times.mean():10.3f} s per episode", flush=True)
    return rows


def measured_in(tree: str | None, env_id: str, args: argparse.Namespace) -> list[dict]:
    """The rows of one scenario measured in a fresh process of code tree ``tree`` (None: this)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "rows.json"
        cmd = [__file__, "--env", env_id, "--episodes", str(args.episodes), "--json", str(out)]
        run_in_tree(tree, [*cmd, "--agent", *args.agent])
        return json.loads(out.read_text())["rows"]


def baseline_rows(env_ids: list[str], args: argparse.Namespace) -> list[dict]:
    """Before (``args.baseline``) and after (this tree), alternately per scenario."""
    rows = []
    print(f"{'env':22s} {'agent':12s} {'before s':>9s} {'after s':>9s} {'after/before':>12s} costs")
    for env_id in env_ids:
        before = measured_in(args.baseline, env_id, args)
        after = measured_in(None, env_id, args)
        for b, a in zip(before, after, strict=True):
            ratio = a["decision_s_per_episode"] / b["decision_s_per_episode"]
            same = "same" if a["costs"] == b["costs"] else "DIFFER"
            rows.append(
                dict(
                    env=env_id,
                    agent=a["agent"],
                    episodes=a["episodes"],
                    before_s_per_episode=b["decision_s_per_episode"],
                    after_s_per_episode=a["decision_s_per_episode"],
                    after_over_before=ratio,
                    same_costs=a["costs"] == b["costs"],
                )
            )
            print(
                f"{env_id:22s} {a['agent']:12s} {b['decision_s_per_episode']:9.3f} "
                f"{a['decision_s_per_episode']:9.3f} {ratio:12.2f} {same}",
                flush=True,
            )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--env", nargs="+", default=sorted(bot_env.registration.ALL_SCENARIO_IDS))
    parser.add_argument("--agent", nargs="+", default=list(AGENTS))
    parser.add_argument("--episodes", type=int, default=3, help="timed episodes per row")
    parser.add_argument(
        "--baseline", metavar="DIR", help="also measure this code tree, alternately (see above)"
    )
    parser.add_argument("--json")
    args = parser.parse_args()
    env_ids = [bot_env.registration.check_env_id(e, "--env") for e in args.env]
    if args.baseline:
        write_json(args.json, baseline_rows(env_ids, args))
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # replaced infeasible moves are flagged
        rows = [row for env_id in env_ids for row in measure(env_id, args.agent, args.episodes)]
    write_json(args.json, rows)


if __name__ == "__main__":
    main()
