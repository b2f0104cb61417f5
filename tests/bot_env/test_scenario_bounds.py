"""Issue 24: the scenario floats whose extreme values overflow the physics have a range.

``time_step: 3.8e-303`` used to load and then raise deep inside the TMA (the carrier's
velocity, a lattice move over the time step, overflowed to inf in the Doppler shift). Each
such float is now refused at load with the one-line error naming it; the bounds themselves
load and a step runs.
"""

import warnings

import numpy as np
import pytest

from bot_env.envs.bot_env import BOTEnv
from bot_env.scenario import load_scenario
from bot_env.validation import ConfigError

LATTICE_HW = [1, 1, 2]  # scenario3's half-widths


def lattice(step):
    """A ``carrier.lattice`` override with scenario3's half-widths."""
    return {"carrier": {"lattice": {"step": step, "half_width": LATTICE_HW}}}


@pytest.mark.parametrize(
    ("overrides", "field", "value"),
    [
        ({"time_step": 3.8e-303}, "time_step", "3.8e-303"),  # the fuzz's case
        ({"time_step": 1e-4}, "time_step", "0.0001"),
        ({"time_step": 5e-324}, "time_step", "5e-324"),
        (lattice([1e300, 100.0, 25.0]), "carrier.lattice.step[0]", "1e+300"),
        (lattice([100.0, 1.7e308, 25.0]), "carrier.lattice.step[1]", "1.7e+308"),
        (lattice([100.0, 100.0, 1e300]), "carrier.lattice.step[2]", "1e+300"),
        (lattice([100.0, 100.0, 11_001.0]), "carrier.lattice.step[2]", "11001"),
    ],
)
def test_extreme_floats_are_refused_at_load(overrides, field, value):
    with pytest.raises(ConfigError) as info:
        load_scenario("scenario3", overrides)
    msg = str(info.value)
    assert "\n" not in msg, msg
    assert msg.startswith(f"{field}: got "), msg
    assert value in msg and "allowed: " in msg, msg


@pytest.mark.parametrize(
    "overrides",
    [
        {"time_step": 1e-3},  # the shortest step, with scenario3's 100 m moves: 1e5 m/s
        {"time_step": 3600.0, "prefix_steps": 1, "horizon_steps": 2},  # the longest (54 km)
        lattice([1e5, 1e5, 11_000.0]),
        {"time_step": 1e-3, **lattice([1e5, 1e5, 11_000.0])},  # the largest move per step
    ],
)
def test_the_bounds_load_and_step(overrides):
    """Each bound itself loads; reset (scenario3's filtering prefix) and one step stay finite."""
    env = BOTEnv(load_scenario("scenario3", overrides))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # replaced moves, clipped estimates
        obs, info = env.reset(seed=0)
        for action in (env.scenario.carrier.lattice.zero_action, int(info["action_mask"].argmax())):
            obs, reward, _, _, info = env.step(action)
            assert np.all(np.isfinite(obs)) and np.isfinite(reward) and np.isfinite(info["cost"])
