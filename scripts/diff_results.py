"""Compare the numbers of two ``bot compare`` / ``bot eval`` output folders, timings aside.

    python scripts/diff_results.py out/before out/after
    python scripts/diff_results.py out/before out/after --largest   # one line per field

Reads ``summary.json`` and ``episodes.json`` (and the RL per-model files when both folders have
them) and compares every field except wall-clock times, exactly (``==`` on the parsed JSON
values, so to the last digit). Prints the differing fields and exits 1 if there are any, 0 if
the two runs gave the same numbers. Used to show that a refactor changed no result.
``--largest`` prints, instead of every difference, one line per (file, field) that differs: how
many rows differ and the largest absolute and relative difference (numbers) — the size of a
rounding-level change at a glance.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

FILES = ("summary.json", "episodes.json", "summary_rl_models.json", "episodes_rl_models.json")
#: wall-clock fields: they differ between any two runs
TIMING = ("decision_", "replan_p", "compute_per_episode_s", "elapsed")


def _is_timing(key: str) -> bool:
    return any(key.startswith(t) for t in TIMING)


def _same(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def _row_key(row: dict) -> tuple:
    return (row.get("env", row.get("env_id")), row.get("agent"), row.get("seed"))


def diff_rows(name: str, a: list[dict], b: list[dict]) -> list[str]:
    """Differences between two lists of result rows (matched by env, agent and seed)."""
    ia, ib = {_row_key(r): r for r in a}, {_row_key(r): r for r in b}
    out = [f"{name}: row {k} only in the first" for k in sorted(set(ia) - set(ib), key=str)]
    out += [f"{name}: row {k} only in the second" for k in sorted(set(ib) - set(ia), key=str)]
    for k in sorted(set(ia) & set(ib), key=str):
        ra, rb = ia[k], ib[k]
        for field in sorted(set(ra) | set(rb)):
            if _is_timing(field):
                continue
            if not _same(ra.get(field), rb.get(field)):
                out.append(f"{name}: {k} {field}: {ra.get(field)!r} != {rb.get(field)!r}")
    return out


def largest_differences(name: str, a: list[dict], b: list[dict]) -> list[str]:
    """One line per differing field of two row lists: rows that differ, largest abs/rel change."""
    ia = {_row_key(r): r for r in a}
    by_field: dict[str, list[tuple[float, float] | None]] = {}
    for row in b:
        other = ia.get(_row_key(row))
        if other is None:
            continue
        for field in sorted(set(row) | set(other)):
            x, y = other.get(field), row.get(field)
            if _is_timing(field) or _same(x, y):
                continue
            numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (x, y))
            change = (abs(y - x), abs(y - x) / max(abs(x), abs(y))) if numeric else None
            by_field.setdefault(field, []).append(change)
    out = []
    for field, changes in by_field.items():
        numbers = [c for c in changes if c is not None and not math.isnan(c[0])]
        text = f"{name}: {field}: {len(changes)} of {len(b)} rows differ"
        if numbers:
            text += (
                f", largest |difference| {max(c[0] for c in numbers):.3g}, "
                f"relative {max(c[1] for c in numbers):.3g}"
            )
        if len(numbers) < len(changes):
            text += f" ({len(changes) - len(numbers)} not numbers or NaN on one side)"
        out.append(text)
    return out


def main(argv: list[str] | None = None) -> int:
    """Compare two result folders; exit code 1 if any number differs."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("first", type=Path)
    p.add_argument("second", type=Path)
    p.add_argument(
        "--largest", action="store_true", help="one line per differing field (largest change)"
    )
    args = p.parse_args(argv)
    differences, compared = [], 0
    for name in FILES:
        fa, fb = args.first / name, args.second / name
        if not (fa.exists() and fb.exists()):
            continue
        a, b = json.loads(fa.read_text()), json.loads(fb.read_text())
        differences += diff_rows(name, a, b)
        compared += len(a)
        if args.largest:
            for line in largest_differences(name, a, b):
                print(line)
    if not args.largest:
        for line in differences:
            print(line)
    print(
        f"compared {compared} rows of {args.first} and {args.second}: "
        f"{len(differences)} differences (timings ignored)"
    )
    return 1 if differences or not compared else 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except BrokenPipeError:  # piped into head: the reader has what it wanted
        sys.stderr.close()
        sys.exit(1)
