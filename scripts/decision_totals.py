"""Where a finished run's time went: the agents' decision time, summed over its episodes.

    python scripts/decision_totals.py out/compare_full            # per agent, all scenarios
    python scripts/decision_totals.py out/compare_full --by-env   # per (scenario, agent)

Reads ``RUN/episodes.jsonl``: each episode's ``decision_total_s`` (the agent's ``reset`` and
``act`` over the episode, s). An RL algorithm's models (``ppo[0]``, ``ppo[1]``, ...) count
as the algorithm. The sum is CPU time of the workers, not the run's wall time (with W
workers the decisions take about sum / W of it); the env's own steps are not in it.
"""

from __future__ import annotations

import argparse
import json
import re
from collections import defaultdict
from pathlib import Path

MODEL = re.compile(r"^(.+)\[\d+\]$")  # an RL model's label: ALGO[training seed]


def decision_totals(run: Path, by_env: bool = False) -> dict[tuple[str, ...], tuple[int, float]]:
    """``{(agent,) or (env id, agent): (episodes, summed decision time in s)}``, largest first."""
    sums: dict[tuple[str, ...], list[float]] = defaultdict(lambda: [0, 0.0])
    for line in (run / "episodes.jsonl").read_text().splitlines():
        r = json.loads(line)
        match = MODEL.match(r["agent"])
        agent = match[1] if match else r["agent"]
        key = (r["env_id"], agent) if by_env else (agent,)
        sums[key][0] += 1
        sums[key][1] += float(r["decision_total_s"])
    ordered = sorted(sums.items(), key=lambda kv: -kv[1][1])
    return {k: (int(n), t) for k, (n, t) in ordered}


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("run", type=Path, help="a bot compare / bot eval --out folder")
    parser.add_argument("--by-env", action="store_true", help="per (scenario, agent)")
    args = parser.parse_args()
    totals = decision_totals(args.run, args.by_env)
    grand = sum(t for _, t in totals.values())
    print(f"{'row':40s} {'episodes':>8s} {'decision s':>11s} {'s/episode':>10s} {'share':>6s}")
    for key, (n, t) in totals.items():
        name = " ".join(k.split("/")[-1] for k in key)
        print(f"{name:40s} {n:8d} {t:11.1f} {t / n:10.3f} {t / grand:6.1%}")
    print(f"{'all':40s} {sum(n for n, _ in totals.values()):8d} {grand:11.1f}")


if __name__ == "__main__":
    main()
