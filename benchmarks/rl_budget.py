"""RL baselines against the planner: learning curves and final policies on common seeds.

    python scripts/train_baselines.py --timesteps 100000       # trains models/ (once)
    python benchmarks/rl_budget.py --episodes 20 --json out.json
    python benchmarks/rl_budget.py --episodes 0              # learning curves only

1. Learning curves: mean cost per step (dB) of each (algo, scenario), averaged over seeds, at
   each evaluation of training (held-out seeds, ``models/*/*/<seed>.learning_curve.csv``;
   cost = -reward / (reward_scale * horizon)), to see where the curve flattens.
   Then the convergence criterion (``agents.experiments.convergence``): per model, the
   least-squares improvement of the held-out cost over the last 30% of its budget, flat when
   below 0.1 dB, and the same on the mean over its training seeds.
2. Final policies: every model of ``models/manifest.json`` evaluated on the common seeds
   0..episodes-1 (the planner benchmark's seeds), with regret against the oracle and the
   paired difference against the improved planner (each policy's cost averaged over its
   training seeds); training steps and wall time from the manifest.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from dataclasses import asdict
from pathlib import Path

import gymnasium as gym
import numpy as np
from common import write_json  # benchmarks/common.py: {"meta", "rows"} JSON

import bot_env  # noqa: F401
from agents.experiments.compare import learning_curve
from agents.experiments.convergence import FLAT_THRESHOLD_DB, TAIL_SHARE, tail_trend
from agents.experiments.evaluation import run_episode
from agents.experiments.statistics import mean_ci
from agents.registry import make_agent

ROOT = Path(__file__).resolve().parent.parent


def learning_curves(models: Path, manifest: list[dict], window: int = 50_000) -> list[dict]:
    """Mean cost per step against training steps, per (algo, env), averaged over seeds.

    Printed as means over windows of ``window`` training steps (an evaluation every 10k steps
    on a few held-out episodes is noisy); the JSON rows keep every evaluation.
    """
    rows = []
    curves: dict[tuple[str, str], dict[int, list[float]]] = defaultdict(lambda: defaultdict(list))
    per_model: list[tuple[str, str, int, np.ndarray, np.ndarray]] = []
    after: dict[tuple[str, str, str], float] = {}  # continued runs: judged on their own points
    for rec in manifest:
        scen = gym.make(rec["env"]).unwrapped.scenario
        path = models / Path(rec["model"]).with_suffix("").as_posix()
        path = path.parent / f"{path.name}.learning_curve.csv"
        if not path.exists():
            continue
        steps, cost = learning_curve(path, scen.reward_scale, scen.horizon_steps)
        name = rec.get("name", rec["algo"])
        per_model.append((name, rec["env"], int(rec["seed"]), steps, cost))
        if "extended_from" in rec:
            after[(name, rec["env"], str(rec["seed"]))] = float(rec["extended_from"]["timesteps"])
        for step, c in zip(steps, cost, strict=True):
            curves[(name, rec["env"])][int(step)].append(float(c))
    print(
        "\nLearning curves: mean cost per step (dB) on held-out seeds, mean over training seeds "
        f"and over windows of {window // 1000}k steps (label: the window's end)"
    )
    for (algo, env_id), by_step in sorted(curves.items()):
        steps = sorted(by_step)
        ends = sorted({-(-s // window) * window for s in steps})
        text = " ".join(
            f"{end // 1000}k:"
            f"{np.mean([np.mean(by_step[s]) for s in steps if end - window < s <= end]):.1f}"
            for end in ends
        )
        print(f"{algo:21s} {env_id:22s} {text}")
        rows.append(
            {
                "part": "curve",
                "algo": algo,
                "env": env_id,
                "timesteps": steps,
                "cost": [float(np.mean(by_step[s])) for s in steps],
            }
        )
    rows += flatness(per_model, curves, after)
    return rows


def flatness(
    per_model: list[tuple[str, str, int, np.ndarray, np.ndarray]],
    curves: dict[tuple[str, str], dict[int, list[float]]],
    after: dict[tuple[str, str, str], float] | None = None,
) -> list[dict]:
    """The convergence criterion per model and on each (algo, env)'s mean over seeds.

    ``after``: for (name, env, seed) of a continued run, the step it was continued from; its
    trend is over its own evaluations only (``tail_trend(after=...)``; ``*`` in the table),
    and the seed mean's too when every seed was continued.
    """
    after = dict(after or {})  # the seed means are added: the caller's dict stays as given
    print(
        f"\nConvergence: least-squares improvement of the held-out cost over the last "
        f"{TAIL_SHARE:.0%} of the budget (dB; flat: < {FLAT_THRESHOLD_DB} dB), 95% interval, "
        "evaluations in the tail, fitted cost at the tail's start and end (*: a continued "
        "run, over the continuation's own evaluations)"
    )
    rows = []
    items = [(n, e, str(s), t, c) for n, e, s, t, c in sorted(per_model, key=lambda m: m[:3])]
    for (name, env_id), by_step in sorted(curves.items()):
        steps = sorted(by_step)
        if len({len(by_step[s]) for s in steps}) == 1:  # every seed at every point
            mean = np.array([np.mean(by_step[s]) for s in steps])
            items.append((name, env_id, "mean", np.array(steps, dtype=float), mean))
            starts = [a for (n, e, _), a in after.items() if (n, e) == (name, env_id)]
            n_seeds = len({s for n, e, s, _, _ in per_model if (n, e) == (name, env_id)})
            if starts and len(starts) == n_seeds:
                after[(name, env_id, "mean")] = max(starts)
    for name, env_id, seed, steps, cost in items:
        since = after.get((name, env_id, seed))
        try:
            trend = tail_trend(steps, cost, after=since)
        except Exception as err:  # too short a curve: say so, keep the others
            print(f"  {name:21s} {env_id:22s} {seed:>4s}  -- ({err})")
            continue
        mark = "*" if since is not None else " "
        print(
            f"  {name:21s} {env_id:22s} {seed:>4s}{mark} {trend.improvement_db:+6.2f} "
            f"[{trend.ci_low_db:+6.2f}, {trend.ci_high_db:+6.2f}]  n={trend.n_points:2d}  "
            f"{trend.first_db:6.2f} -> {trend.last_db:6.2f}  "
            f"{'flat' if trend.flat else 'NOT FLAT'}"
        )
        rows.append(
            {
                "part": "flatness",
                "algo": name,
                "env": env_id,
                "seed": seed,
                "continued_from": since,
                **asdict(trend),
            }
        )
    return rows


def final_policies(models: Path, manifest: list[dict], episodes: int) -> list[dict]:
    rows = []
    by_env = defaultdict(list)
    for rec in manifest:
        by_env[rec["env"]].append(rec)
    print(
        f"\nFinal policies on common seeds 0..{episodes - 1}: mean cost per step (dB), regret "
        "vs oracle; planner for reference"
    )
    for env_id, recs in sorted(by_env.items()):
        env = gym.make(env_id)
        seeds = range(episodes)
        oracle = np.array(
            [run_episode(env, make_agent("oracle", env, s), s).mean_cost for s in seeds]
        )
        groups: dict[str, list] = defaultdict(list)
        for rec in recs:
            agent_spec = f"{rec['algo']}:{models / rec['model']}"
            cost = np.array(
                [run_episode(env, make_agent(agent_spec, env, s), s).mean_cost for s in seeds]
            )
            groups[rec["algo"]].append((cost, rec))
        mdp = np.array([run_episode(env, make_agent("mdp", env, s), s).mean_cost for s in seeds])
        groups["mdp (planner)"] = [(mdp, {"timesteps": 0, "wall_time_s": 0.0})]
        print(f"\n{env_id}  (oracle {oracle.mean():.2f} dB)")
        for name, items in groups.items():
            per_seed = np.mean([c for c, _ in items], axis=0)  # mean over training seeds
            c, c_ci = mean_ci(per_seed)
            g, g_ci = mean_ci(per_seed - oracle)
            d, d_ci = mean_ci(per_seed - mdp)  # paired against the planner
            steps = int(np.mean([r["timesteps"] for _, r in items]))
            wall = float(np.mean([r["wall_time_s"] for _, r in items]))
            rows.append(
                {
                    "part": "final",
                    "env": env_id,
                    "agent": name,
                    "cost": c,
                    "cost_ci": c_ci,
                    "regret": g,
                    "regret_ci": g_ci,
                    "minus_planner": d,
                    "minus_planner_ci": d_ci,
                    "training_steps": steps,
                    "training_wall_s": wall,
                    "training_seeds": len(items),
                }
            )
            print(
                f"  {name:14s} {c:7.2f} ± {c_ci:4.2f}   regret {g:6.2f} ± {g_ci:4.2f}   "
                f"minus planner {d:+6.2f} ± {d_ci:4.2f}   {steps:>7d} steps, "
                f"{wall:5.0f} s training, {len(items)} training seeds"
            )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--models", default=str(ROOT / "models"))
    parser.add_argument(
        "--episodes", type=int, default=20, help="common seeds per policy; 0: curves only"
    )
    parser.add_argument("--window", type=int, default=50_000, help="training steps per mean")
    parser.add_argument("--json")
    args = parser.parse_args()
    if args.episodes < 0 or args.window <= 0:
        raise SystemExit(
            f"--episodes must be >= 0 (got {args.episodes}) and --window > 0 (got {args.window})"
        )
    models = Path(args.models)
    manifest = json.loads((models / "manifest.json").read_text())
    rows = learning_curves(models, manifest, args.window)
    if args.episodes:
        rows += final_policies(models, manifest, args.episodes)
    write_json(args.json, rows)


if __name__ == "__main__":
    main()
