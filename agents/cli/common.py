"""What the ``bot`` subcommands share: the parallel-job options."""

from __future__ import annotations

import argparse

from agents.experiments.parallel import BACKENDS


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
