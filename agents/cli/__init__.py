"""The ``bot`` command line, one module per subcommand (``bot --help`` lists them).

A bad option or config ends in one line naming the field, the value and what is allowed (exit 2).
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence
from typing import TextIO

import bot_env
from agents.cli import compare, evaluate, field, oceans, render, train
from bot_env.validation import ConfigError

COMMANDS = (field, evaluate, compare, render, train, oceans)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``bot`` (one sub-parser per subcommand)."""
    parser = argparse.ArgumentParser(
        prog="bot", description="bot_env: bearings-only tracking with trajectory control"
    )
    parser.add_argument("--version", action="version", version=f"bot_env {bot_env.__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for module in COMMANDS:
        module.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``bot`` console script; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    args.argv = argv
    _show_progress_lines()
    try:
        return int(args.func(args))
    except ConfigError as err:
        print(f"bot {args.command}: error: {err}", file=sys.stderr)
        return 2


class _StderrHandler(logging.StreamHandler):
    """A handler that writes to whatever ``sys.stderr`` is when a line is emitted."""

    _bot_cli = True

    @property
    def stream(self) -> TextIO:
        """The present ``sys.stderr`` (pytest and tqdm swap it)."""
        return sys.stderr

    @stream.setter
    def stream(self, value: object) -> None:  # the base class sets it; we use sys.stderr
        pass


def _show_progress_lines() -> None:
    """Print the ``bot_env`` logger's INFO lines (e.g. TL fields being computed) on a terminal."""
    log = logging.getLogger("bot_env")
    if not sys.stderr.isatty() or any(getattr(h, "_bot_cli", False) for h in log.handlers):
        return
    handler = _StderrHandler()
    handler.setFormatter(logging.Formatter("%(message)s"))
    log.addHandler(handler)
    log.setLevel(logging.INFO)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
