"""A paired difference between two agents of a finished run, for pairs the report does not test.

    python scripts/paired_test.py out/compare_full bot_env/Scenario5-v0 mdp_window:ppo
    python scripts/paired_test.py RUN ENV_ID A:B [C:D ...]

The report tests every agent against the reference (``mdp``) and ``open_loop``; this prints
``A − B`` (mean cost per step, dB) over the episodes both ran, its 95% Student-t CI
(:func:`agents.experiments.statistics.mean_ci`) and the paired t-test's p-value (uncorrected),
from ``RUN/episodes.jsonl``. An RL algorithm's name (``ppo``) stands for the mean of its models
(``ppo[0]``, ``ppo[1]``, ...) on each episode, as in the report's rows.
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import numpy as np
from scipy import stats

from agents.experiments.statistics import mean_ci

MODEL = re.compile(r"^(.+)\[\d+\]$")  # an RL model's label: ALGO[training seed]


def episode_costs(run: Path, env_id: str) -> dict[str, dict[int, float]]:
    """Mean cost per episode seed of every agent of ``env_id`` (RL models averaged per algo)."""
    path = run / "episodes.jsonl"
    if not path.exists():
        raise SystemExit(f"run: {run} has no episodes.jsonl (a bot compare or bot eval folder)")
    sums: dict[str, dict[int, list[float]]] = {}
    for line in path.read_text().splitlines():
        d = json.loads(line)
        if d["env_id"] != env_id:
            continue
        for name in {d["agent"], *(m[1] for m in [MODEL.match(d["agent"])] if m)}:
            sums.setdefault(name, {}).setdefault(int(d["seed"]), []).append(d["mean_cost"])
    if not sums:
        raise SystemExit(f"env: {env_id} has no episodes in {path}")
    return {a: {s: float(np.mean(c)) for s, c in by.items()} for a, by in sums.items()}


def paired(costs: dict[str, dict[int, float]], a: str, b: str) -> dict:
    """``a − b`` over the seeds both ran: mean, CI half-width, p (t-test), n."""
    for name in (a, b):
        if name not in costs:
            raise SystemExit(f"pair: no agent {name!r}; allowed: {', '.join(sorted(costs))}")
    seeds = sorted(set(costs[a]) & set(costs[b]))
    diff = np.array([costs[a][s] - costs[b][s] for s in seeds])
    mean, ci = mean_ci(diff)
    p = float(stats.ttest_1samp(diff, 0.0).pvalue) if diff.size > 1 and np.std(diff) > 0 else 1.0
    return {"a": a, "b": b, "diff": mean, "ci": ci, "p": p, "n": int(diff.size)}


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("run", type=Path, help="a bot compare (or bot eval) output folder")
    parser.add_argument("env", help="an env id of the run, e.g. bot_env/Scenario5-v0")
    parser.add_argument("pairs", nargs="+", help="A:B, e.g. mdp_window:ppo (A − B)")
    args = parser.parse_args()
    costs = episode_costs(args.run, args.env)
    for pair in args.pairs:
        if pair.count(":") != 1:
            raise SystemExit(f"pair: got {pair!r}; allowed: A:B with two agent names")
        r = paired(costs, *pair.split(":"))
        print(
            f"{args.env}  {r['a']} − {r['b']}: {r['diff']:+.3f} ± {r['ci']:.3f} dB/step "
            f"(p = {r['p']:.2g}, n = {r['n']})"
        )


if __name__ == "__main__":
    main()
