"""Paths and command lines as records write them: nothing of one machine (docs/rl.md).

A record (``models/manifest.json``, a tuning study's ``study.json`` and ``study.db``) names a
file under the repository by its path relative to the repository root, and a folder outside
it as ``<runs>/<its last name>``: ``/any/where/runs`` is recorded ``<runs>/runs``.
"""

from __future__ import annotations

import os
from pathlib import Path

#: the repository root (the checkout holding ``agents/``, ``scripts/``)
ROOT = Path(__file__).resolve().parents[2]
#: what a record writes for a folder outside the repository (docs/rl.md)
OUTSIDE = "<runs>"


def portable_path(path: str | Path) -> str:
    """``path`` as a record names it: relative to the repository root when under it.

    A path outside the repository keeps only its last name, after :data:`OUTSIDE`
    (``/any/where/runs`` -> ``<runs>/runs``): records name nothing of one machine.
    """
    full = Path(path).resolve()
    if full.is_relative_to(ROOT):
        return full.relative_to(ROOT).as_posix() or "."
    return f"{OUTSIDE}/{full.name}"


def portable_command(words: list[str]) -> str:
    """The command line ``words`` with each absolute path (also ``--opt=PATH``) made portable.

    Relative words are kept as typed (the repository root is the working folder).
    """
    out = []
    for word in words:
        key, eq, value = word.partition("=")
        if word.startswith("--") and eq and os.path.isabs(value):
            out.append(f"{key}={portable_path(value)}")
        elif os.path.isabs(word):
            out.append(portable_path(word))
        else:
            out.append(word)
    return " ".join(out)
