"""What the ``bot`` subcommands share: the sub-parsers protocol, parallel and run-folder options."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, Protocol

from agents.experiments.parallel import BACKENDS


class SubParsers(Protocol):
    """What ``ArgumentParser.add_subparsers()`` returns (argparse's class of it is private)."""

    def add_parser(self, name: str, **kwargs: Any) -> argparse.ArgumentParser:
        """Register the subcommand ``name`` and return its parser."""
        ...


def add_parallel_arguments(p: argparse.ArgumentParser) -> None:
    """``--workers``, ``--backend`` and ``--ray-address``."""
    p.add_argument(
        "--workers", type=int, default=None, help="parallel jobs (default: the usable CPUs)"
    )
    p.add_argument(
        "--backend",
        default="local",
        choices=list(BACKENDS),
        help="local processes, or Ray (pip install bot_env[ray])",
    )
    p.add_argument(
        "--ray-address",
        default=None,
        help="join this Ray cluster ('auto', 'ray://host:10001'); default: a local Ray",
    )


def add_out_arguments(p: argparse.ArgumentParser, default: Path) -> None:
    """``--out`` (a run folder, ``default`` if not given), ``--overwrite``, ``--resume``."""
    p.add_argument(
        "--out",
        type=Path,
        default=default,
        help=f"output folder, new or empty unless --overwrite or --resume (default: {default})",
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="the folder is not empty: delete the files a previous run wrote there (only those) "
        "and start afresh",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="finish the interrupted run in --out (same settings): episodes of its "
        "episodes.jsonl are not run again",
    )
