"""The ``bot`` command line, one module per subcommand.

``bot field``
    Compute (or load from cache) a PyRAM transmission-loss field and draw its propagation
    diagram: ``bot field --ocean temperate --source-depth 100 --frequency 300 --out tl.png``.
``bot eval``
    Run agents on common seeds and report: ``bot eval --env bot_env/Scenario3-v0 --agent mdp
    --agent ce_mpc --episodes 20 --seed 0 --out DIR`` prints a table and writes
    ``episodes.{csv,json}``, ``summary.json``, ``report.md`` and one episode figure per env.
``bot compare``
    Every agent (classical, the planner, the RL models, the oracle) on every scenario on
    common seeds, into a Markdown/HTML report: ``bot compare --config paper --out DIR``
    (``--quick`` for a few episodes; ``--workers N``, ``--backend ray``). ``bot demo`` is
    ``bot compare --quick``.
``bot render``
    Animate one episode: ``bot render --env bot_env/Scenario3-v0 --agent mdp --seed 0 --out
    episode.gif`` (or a saved record: ``--record ep.npz``).
``bot train``
    Train an RL baseline: ``bot train --algo ppo --env bot_env/Scenario1-v0 --timesteps 100000
    --seed 0``; evaluate it with ``bot eval --agent ppo:runs/ppo/.../model.zip``.
``bot oceans``
    List the shipped oceans.

``bot eval`` and ``bot compare`` write into a run folder checked before any work: a used
folder is refused unless ``--overwrite`` (replace the previous run's files) or ``--resume``
(finish an interrupted run of the same settings from its ``episodes.jsonl``) is given
(:mod:`agents.experiments.outputs`).

A bad option or config ends in one line naming the field, the value and what is allowed, with
exit code 2.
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
    """Print the ``bot_env`` logger's INFO lines (e.g. TL fields being computed) on stderr.

    Only on a terminal: piped or captured output (logs, tests) keeps its lines as they were.
    """
    log = logging.getLogger("bot_env")
    if not sys.stderr.isatty() or any(getattr(h, "_bot_cli", False) for h in log.handlers):
        return
    handler = _StderrHandler()
    handler.setFormatter(logging.Formatter("%(message)s"))
    log.addHandler(handler)
    log.setLevel(logging.INFO)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
