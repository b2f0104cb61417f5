"""Copy a `bot compare` report into docs/results/ (the report, its figures and summaries).

    bot compare --out out/compare_full            # the full comparison (100 episodes per cell)
    python scripts/publish_results.py out/compare_full
    python scripts/results_tables.py --write      # then the README's and docs/results.md's tables

Copies report.md/.html, summary.md/.json, summary_rl_models.json and every PNG/GIF the report
references; leaves the per-episode files (episodes*.json/csv, a few MB) out.
"""

from __future__ import annotations

import argparse
import re
import shutil
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("report_dir", type=Path, help="the --out folder of bot compare")
    parser.add_argument("--dest", type=Path, default=ROOT / "docs" / "results")
    args = parser.parse_args()
    report = args.report_dir / "report.md"
    if not report.exists():
        raise SystemExit(f"report_dir: {args.report_dir} has no report.md (run bot compare)")
    args.dest.mkdir(parents=True, exist_ok=True)
    names = ["report.md", "report.html", "summary.md", "summary.json", "summary_rl_models.json"]
    names += re.findall(r"\]\(([^)]+)\)", report.read_text())
    for name in names:
        src = args.report_dir / name
        if src.exists():
            shutil.copy(src, args.dest / name)
    size = sum(p.stat().st_size for p in args.dest.iterdir()) / 1024
    print(f"copied {len(names)} files to {args.dest} ({size:.0f} KB)")
    print("the README's and docs/results.md's tables: python scripts/results_tables.py --write")


if __name__ == "__main__":
    main()
