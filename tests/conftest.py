"""Shared fixtures: small, fast oceans and grids so the suite never needs a big field."""

from __future__ import annotations

import os

import pytest

from bot_env.acoustics.settings import FieldGrid
from bot_env.ocean import Ocean


def small_ocean_spec(**overrides) -> dict:
    """A 1000 m deep ocean with a weak thermocline: cheap for PyRAM at 100 Hz."""
    spec = {
        "name": "test-small",
        "water_depth": 1000.0,
        "sound_speed": {
            "kind": "thermocline",
            "surface_speed": 1510.0,
            "mixed_layer_depth": 50.0,
            "mixed_layer_gradient": 0.016,
            "thermocline_depth": 300.0,
            "thermocline_bottom_speed": 1490.0,
            "deep_gradient": 0.0165,
        },
        "seabed": {"sound_speed": 1600.0, "density": 1.8, "attenuation": 0.8},
        "volume_absorption": "thorp",
    }
    spec.update(overrides)
    return spec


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


def episode_cost(env, agent, seed):
    """Mean stage cost of one episode of ``agent``; fails if it ever sends an infeasible move."""
    import numpy as np

    env.reset(seed=seed)
    agent.end_episode()
    costs, done = [], False
    while not done:
        _, _, term, trunc, info = env.step(agent.decide())
        assert not info["action_replaced"], f"{agent.name} sent an infeasible action"
        costs.append(info["cost"])
        done = term or trunc
    return float(np.mean(costs))
