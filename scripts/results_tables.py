"""Print the README's and docs/results.md's tables from a `bot compare` summary.

    python scripts/results_tables.py docs/results/summary.json          # regret table
    python scripts/results_tables.py docs/results/summary.json --paired # agent - mdp
    python scripts/results_tables.py docs/results/summary.json --tail   # p95 / worst regret
    python scripts/results_tables.py docs/results/summary.json --iqm    # regret IQM [95% CI]
    python scripts/results_tables.py docs/results/summary.json --against open_loop  # agent - it
    python scripts/results_tables.py docs/results/summary.json --counter  # counter-detected %

Rows in the report's order (oracle, the reference, the rest as in the experiment); the
oracle's row gives its absolute mean cost (with ``--iqm``: the IQM of its cost). Tables are
:mod:`tabulate`'s GitHub Markdown, cells as written (no number reformatted).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from tabulate import tabulate

ENVS = [f"bot_env/Scenario{i}-v0" for i in range(1, 6)]
LABELS = {
    "oracle": "oracle (privileged bound)",
    "mdp": "**quantized MDP planner, default (`mdp`: open-loop feedback)**",
    "no_control": "no control",
    "random": "random feasible",
    "greedy": "greedy",
    "best_fixed_depth": "best fixed depth",
    "ce_mpc": "certainty-equivalent MPC",
    "open_loop": "best open-loop plan (no feedback)",
    "rollout_bfd": "rollout over best fixed depth",
    "mdp_paper": "quantized MDP, paper mode (`mdp_paper`)",
    "mdp_window": "quantized MDP, 5-step window (`mdp_window`)",
    "ppo": "PPO",
    "dqn": "DQN",
    "maskable_ppo": "MaskablePPO",
    "maskable_ppo_planner": "MaskablePPO + the planner's features",
}


def _cell(row: dict | None, key: str, sign: bool = True) -> str:
    if row is None or key not in row or not math.isfinite(row[key]):
        return "–"
    ci = row.get(f"{key}_ci", float("nan"))
    value = f"{row[key]:+.3f}" if sign else f"{row[key]:.3f}"
    return f"{value} ± {ci:.3f}" if math.isfinite(ci) else value


def _iqm(row: dict | None, key: str, digits: int) -> str:
    if row is None or not math.isfinite(row.get(f"{key}_iqm", math.nan)):
        return "–"
    lo, hi = row.get(f"{key}_iqm_lo", math.nan), row.get(f"{key}_iqm_hi", math.nan)
    m = f"{row[f'{key}_iqm']:.{digits}f}"
    return f"{m} [{lo:.{digits}f}, {hi:.{digits}f}]" if math.isfinite(lo + hi) else m


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("summary", type=Path, help="summary.json of bot compare")
    parser.add_argument("--paired", action="store_true", help="agent - reference instead")
    parser.add_argument("--tail", action="store_true", help="p95 / worst per-episode regret")
    parser.add_argument(
        "--iqm", action="store_true", help="interquartile mean of the regret [95%% bootstrap CI]"
    )
    parser.add_argument(
        "--against",
        metavar="AGENT",
        default=None,
        help="agent - AGENT, paired (an agent of the experiment's also_against)",
    )
    parser.add_argument(
        "--counter",
        action="store_true",
        help="the share of controlled steps on which the target's sonar hears the carrier",
    )
    args = parser.parse_args()
    rows = json.loads(args.summary.read_text())
    by = {(r["env"], r["agent"]): r for r in rows}
    agents = list(dict.fromkeys(r["agent"] for r in rows))
    order = ["oracle", "mdp"] + [a for a in agents if a not in ("oracle", "mdp")]
    envs = [e for e in ENVS if any(r["env"] == e for r in rows)]
    table = []
    paired = {k[3:] for r in rows for k in r if k.startswith("vs_") and not k.endswith("_ci")}
    paired.discard("reference")  # that is --paired
    if args.against is not None and args.against not in paired:
        done = sorted(paired)
        raise SystemExit(f"against: got {args.against!r}; allowed: one of {done}")
    for a in order:
        if args.paired and a in ("oracle", "mdp"):
            continue
        if args.against is not None and a in ("oracle", args.against):
            continue
        cells = []
        for e in envs:
            r = by.get((e, a))
            if args.tail:
                cells.append(
                    "–"
                    if r is None or "regret_p95" not in r
                    else f"{r['regret_p95']:.2f} / {r['regret_worst']:.2f}"
                )
            elif args.paired:
                cells.append(_cell(r, "vs_reference"))
            elif args.against is not None:
                cells.append(_cell(r, f"vs_{args.against}"))
            elif args.counter:
                cells.append(f"{r['counter_detection_pct']:.0f}%" if r else "–")
            elif args.iqm:
                iqm = _iqm(r, "cost", 2) if a == "oracle" else _iqm(r, "regret", 3)
                cells.append(iqm + " dB" if a == "oracle" and iqm != "–" else iqm)
            elif a == "oracle":
                cells.append(f"{r['cost']:.2f} dB" if r else "–")
            else:
                cells.append(_cell(r, "regret"))
        table.append([LABELS.get(a, a), *cells])
    header = ["agent"] + [f"Scenario {e[-4]}" for e in envs]
    print(tabulate(table, header, tablefmt="github", disable_numparse=True))


if __name__ == "__main__":
    main()
