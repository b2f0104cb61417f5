"""Where bot_env finds its shipped configs and keeps its on-disk cache."""

from __future__ import annotations

import os
from pathlib import Path

import platformdirs

CACHE_ENV_VAR = "BOT_ENV_CACHE_DIR"
CONFIG_ENV_VAR = "BOT_ENV_CONFIG_DIR"


def config_dir() -> Path:
    """The folder of shipped YAML configs (``configs/`` of the source tree).

    ``$BOT_ENV_CONFIG_DIR`` overrides it. In an installed wheel the same files are shipped as
    the package ``bot_env/_configs``.
    """
    env = os.environ.get(CONFIG_ENV_VAR)
    if env:
        return Path(env)
    here = Path(__file__).resolve().parent
    for candidate in (here.parent / "configs", here / "_configs"):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(
        f"bot_env: cannot find the configs folder (looked in {here.parent / 'configs'} and "
        f"{here / '_configs'}); set ${CONFIG_ENV_VAR}"
    )


def cache_dir() -> Path:
    """Root of the disk cache: ``$BOT_ENV_CACHE_DIR``, else the user's cache folder.

    The folder is :mod:`platformdirs`' (on Linux ``$XDG_CACHE_HOME/bot_env``, else
    ``~/.cache/bot_env``), never inside the repository.
    """
    env = os.environ.get(CACHE_ENV_VAR)
    if env:
        return Path(env)
    return Path(platformdirs.user_cache_dir("bot_env", appauthor=False))
