"""``bot oceans``: list the shipped oceans."""

from __future__ import annotations

import argparse

from agents.cli.common import SubParsers


def add_parser(sub: SubParsers) -> None:
    """Register ``bot oceans``."""
    p = sub.add_parser("oceans", help="list the shipped oceans")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print each shipped ocean's name and description."""
    from bot_env.ocean import load_ocean, shipped_oceans

    for name in shipped_oceans():
        ocean = load_ocean(name)
        print(f"{name:12s} {ocean.description}")
    return 0
