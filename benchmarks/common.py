"""What every benchmark shares: the JSON layout ``{"meta": {...}, "rows": [...]}``, a table printer.

``meta`` says where and with what the rows were measured: library versions, the CPU, the
number of CPUs, the git commit (with ``+dirty`` for uncommitted changes), the command line and
the time. Compare numbers as ratios within one file (one run, one machine), never across
machines.

:func:`print_table` prints a finished table with :mod:`tabulate` (columns right-aligned, cells
as written). The scripts that print each row as soon as it is measured (minutes apart, so the
run shows progress) keep their fixed-width f-string lines: a table library needs every row
before it can size the columns.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
from importlib import metadata
from pathlib import Path
from typing import Any

from tabulate import tabulate

ROOT = Path(__file__).resolve().parent.parent
LIBRARIES = (
    "numpy",
    "scipy",
    "numba",
    "gymnasium",
    "filterpy",
    "pyram",
    "stable-baselines3",
    "sb3-contrib",
    "torch",
)


def git_commit() -> str:
    """The checkout's commit (``+dirty`` with uncommitted changes), or ``unknown``."""
    try:
        head = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+dirty" if dirty else "")


def meta() -> dict[str, Any]:
    """Versions, CPU, commit, command and time of this run."""
    versions = {"python": platform.python_version()}
    for name in LIBRARIES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return {
        "versions": versions,
        "cpu": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "usable_cpus": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "commit": git_commit(),
        "command": " ".join([Path(sys.argv[0]).name, *sys.argv[1:]]),
        "time_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


def run_in_tree(tree: str | None, argv: list[str]) -> None:
    """Run ``python *argv`` in a fresh process that imports code tree ``tree`` (None: this one).

    ``PYTHONPATH=tree`` puts an earlier commit's worktree ahead of the installed package, so
    ``--baseline DIR`` benchmarks measure before and after in one run; the output is discarded
    (the child writes its rows to a JSON file named in ``argv``).
    """
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = os.pathsep.join([tree, env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    subprocess.run([sys.executable, *argv], env=env, check=True, stdout=subprocess.DEVNULL)


def print_table(title: str, header: list[str], rows: list[list[str]]) -> None:
    """Print ``title`` after a blank line, then the table (cells as given, right-aligned)."""
    print(f"\n{title}")
    print(tabulate(rows, header, "simple", disable_numparse=True, stralign="right"))


def write_json(path: str | Path | None, rows: Any, **extra: Any) -> None:
    """Write ``{"meta": meta(), "rows": rows, **extra}`` to ``path`` (nothing if None)."""
    if path is None:
        return
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"meta": meta(), "rows": rows, **extra}, indent=2, default=str))
    print(f"wrote {path}")
