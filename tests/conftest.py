"""Shared fixtures: small, fast oceans and grids so the suite never needs a big field.

Helpers shared by several test modules are in ``tests/helpers.py`` (``from helpers import ...``).
The test folders mirror the packages: ``tests/bot_env/...`` and ``tests/agents/...``.
"""

from __future__ import annotations

import os

import pytest
from helpers import small_ocean_spec

from bot_env.acoustics.settings import FieldGrid
from bot_env.ocean import Ocean


@pytest.fixture(autouse=True, scope="session")
def _session_cache(tmp_path_factory):
    """One empty TL cache for the whole session (never the user's): each scenario's fields are
    computed once per run (CI starts with an empty cache)."""
    old = os.environ.get("BOT_ENV_CACHE_DIR")
    os.environ["BOT_ENV_CACHE_DIR"] = str(tmp_path_factory.mktemp("tl-cache"))
    yield
    if old is None:
        os.environ.pop("BOT_ENV_CACHE_DIR", None)
    else:
        os.environ["BOT_ENV_CACHE_DIR"] = old


@pytest.fixture
def small_ocean() -> Ocean:
    return Ocean.from_dict(small_ocean_spec())


@pytest.fixture
def small_grid() -> FieldGrid:
    return FieldGrid(max_range=3000.0, range_step=50.0, max_depth=600.0, depth_step=10.0)


@pytest.fixture
def no_env(monkeypatch):
    """Building a BOTEnv fails the test: errors must come before any env is built."""

    def refuse(*args, **kwargs):
        raise AssertionError("an env was built")

    monkeypatch.setattr("bot_env.envs.bot_env.BOTEnv.__init__", refuse)
    monkeypatch.setattr("bot_env.envs.vector_env.BOTVectorEnv.__init__", refuse)
