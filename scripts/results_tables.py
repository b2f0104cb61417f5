"""Print the README's and docs/results.md's tables from a `bot compare` summary, or rewrite them.

    python scripts/results_tables.py --write   # rewrite every marked table of README.md and
                                               # docs/results.md from docs/results/summary.json
    python scripts/results_tables.py --check   # exit 1 if one differs (as the tests check)
    python scripts/results_tables.py docs/results/summary.json          # regret table
    python scripts/results_tables.py docs/results/summary.json --paired # agent - mdp
    python scripts/results_tables.py docs/results/summary.json --tail   # p95 / worst regret
    python scripts/results_tables.py docs/results/summary.json --iqm    # regret IQM [95% CI]
    python scripts/results_tables.py docs/results/summary.json --against open_loop  # agent - it
    python scripts/results_tables.py docs/results/summary.json --counter  # counter-detected %

Rows in the report's order (oracle, the reference, the rest as in the experiment); the
oracle's row gives its absolute mean cost (with ``--iqm``: the IQM of its cost). Tables are
:mod:`tabulate`'s GitHub Markdown, cells as written (no number reformatted).

A generated table sits in README.md or docs/results.md between two HTML comments (invisible
once rendered), the first naming the table's options::

    <!-- begin results_tables.py --against open_loop -->
    | agent | ...
    <!-- end results_tables.py -->

``--write`` replaces what is between every such pair by what this script prints with those
options from the summary (default ``docs/results/summary.json``); write the markers once around
a new table and ``--write`` keeps it. Text outside the markers is never touched.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import shlex
import sys
from pathlib import Path

from tabulate import tabulate

ROOT = Path(__file__).resolve().parents[1]
SUMMARY = ROOT / "docs" / "results" / "summary.json"
DOCUMENTS = (ROOT / "README.md", ROOT / "docs" / "results.md")
BLOCK = re.compile(
    r"^(<!-- begin results_tables\.py(?P<flags>[^\n]*?) -->\n)(?P<body>.*?)"
    r"^(<!-- end results_tables\.py -->)$",
    flags=re.S | re.M,
)
ENVS = [f"bot_env/Scenario{i}-v0" for i in range(1, 6)]
LABELS = {
    "oracle": "oracle (privileged bound)",
    "mdp_present": "planner given the true present state (privileged reference)",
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


def table(
    rows: list[dict],
    paired: bool = False,
    tail: bool = False,
    iqm: bool = False,
    against: str | None = None,
    counter: bool = False,
) -> str:
    """One table (GitHub Markdown, no trailing newline) of the summary rows of `bot compare`.

    Parameters
    ----------
    rows : list of dict
        ``summary.json``'s rows (one per env and agent).
    paired, tail, iqm, against, counter
        The table: agent - reference; p95 / worst regret (dB/step); the regret's IQM [95% CI];
        agent - ``against`` (an agent the experiment pairs with); counter-detected steps (%).
        None set: the regret against the oracle (dB/step).
    """
    by = {(r["env"], r["agent"]): r for r in rows}
    agents = list(dict.fromkeys(r["agent"] for r in rows))
    first = ["oracle", "mdp_present", "mdp"]
    order = [a for a in first if a in agents or a != "mdp_present"]
    order += [a for a in agents if a not in first]
    envs = [e for e in ENVS if any(r["env"] == e for r in rows)]
    out = []
    pairs = {k[3:] for r in rows for k in r if k.startswith("vs_") and not k.endswith("_ci")}
    pairs.discard("reference")  # that is --paired
    if against is not None and against not in pairs:
        raise SystemExit(f"against: got {against!r}; allowed: one of {sorted(pairs)}")
    for a in order:
        if paired and a in first:
            continue
        if against is not None and a in ("oracle", against):
            continue
        cells = []
        for e in envs:
            r = by.get((e, a))
            if tail:
                cells.append(
                    "–"
                    if r is None or "regret_p95" not in r
                    else f"{r['regret_p95']:.2f} / {r['regret_worst']:.2f}"
                )
            elif paired:
                cells.append(_cell(r, "vs_reference"))
            elif against is not None:
                cells.append(_cell(r, f"vs_{against}"))
            elif counter:
                cells.append(f"{r['counter_detection_pct']:.0f}%" if r else "–")
            elif iqm:
                value = _iqm(r, "cost", 2) if a == "oracle" else _iqm(r, "regret", 3)
                cells.append(value + " dB" if a == "oracle" and value != "–" else value)
            elif a == "oracle":
                cells.append(f"{r['cost']:.2f} dB" if r else "–")
            else:
                cells.append(_cell(r, "regret"))
        out.append([LABELS.get(a, a), *cells])
    header = ["agent"] + [f"Scenario {e[-4]}" for e in envs]
    return str(tabulate(out, header, tablefmt="github", disable_numparse=True))


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "summary", type=Path, nargs="?", default=SUMMARY, help="summary.json of bot compare"
    )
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
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument(
        "--write",
        action="store_true",
        help="rewrite the marked tables of README.md, docs/results.md",
    )
    mode.add_argument(
        "--check", action="store_true", help="exit 1 if a marked table differs from the summary"
    )
    return parser


def table_options(flags: str) -> dict:
    """The :func:`table` options a begin marker names (its flags after ``results_tables.py``)."""
    args = _parser().parse_args(shlex.split(flags))
    return {k: getattr(args, k) for k in ("paired", "tail", "iqm", "against", "counter")}


def blocks(text: str) -> list[tuple[str, str]]:
    """The marked tables of a document: (the begin marker's flags, the table between)."""
    return [(m["flags"].strip(), m["body"].strip("\n")) for m in BLOCK.finditer(text)]


def update(text: str, rows: list[dict]) -> str:
    """``text`` with every marked table replaced by :func:`table` of ``rows`` (same options)."""

    def redraw(m: re.Match) -> str:
        return f"{m[1]}\n{table(rows, **table_options(m['flags']))}\n\n{m[4]}"

    return BLOCK.sub(redraw, text)


def main() -> None:
    args = _parser().parse_args()
    rows = json.loads(args.summary.read_text())
    if not (args.write or args.check):
        print(table(rows, args.paired, args.tail, args.iqm, args.against, args.counter))
        return
    stale = []
    for path in DOCUMENTS:
        text = path.read_text()
        new = update(text, rows)
        state = "up to date" if new == text else "rewritten" if args.write else "STALE"
        print(f"{path.relative_to(ROOT)}: {len(blocks(text))} marked table(s), {state}")
        if new != text:
            stale.append(path.name)
            if args.write:
                path.write_text(new)
    if args.check and stale:
        script = Path(__file__).name
        sys.exit(f"check: {', '.join(stale)} differ from {args.summary}; run {script} --write")


if __name__ == "__main__":
    main()
