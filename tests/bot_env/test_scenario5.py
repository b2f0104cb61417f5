"""Scenario 5: scenario 4 where hiding matters (docs/scenarios.md, "Scenario 5").

Its TL fields are scenario 4's (same ocean, grid and frequencies: 300 Hz target to carrier,
100 Hz carrier to target), so the suite computes no new field for it.
"""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import bot_env
from bot_env.registration import (
    ALL_SCENARIO_IDS,
    EXTRA_SCENARIO_IDS,
    SCENARIO_IDS,
    check_env_id,
    check_env_ids,
)
from bot_env.scenario import load_scenario, read_scenario_dict
from bot_env.validation import ConfigError

ENV_ID = "bot_env/Scenario5-v0"
INFEASIBLE_WARNING = r"BOTEnv: action \d+ .* is infeasible"  # as in tests/bot_env/envs/test_env.py

#: the leaves scenario 5 changes in scenario 4 (dotted paths), and nothing else
CHANGED = {
    "name": "scenario5",
    "description": None,  # any text
    "reference": None,
    "target_sonar.directivity_index": 18.0,
    "target_sonar.detection_threshold": -2.0,
    "cost.high_db": 90.0,
}


def leaves(d, prefix=""):
    """The mapping's leaves as {dotted path: value} (lists are leaves)."""
    out = {}
    for k, v in d.items():
        path = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(leaves(v, f"{path}."))
        else:
            out[path] = v
    return out


def test_registered_outside_the_papers_four():
    assert ENV_ID in gym.registry
    assert EXTRA_SCENARIO_IDS == {ENV_ID: "scenario5"}
    assert sorted(SCENARIO_IDS) == [f"bot_env/Scenario{i}-v0" for i in range(1, 5)]
    assert ALL_SCENARIO_IDS == {**SCENARIO_IDS, ENV_ID: "scenario5"}
    assert bot_env.SCENARIO_IDS is SCENARIO_IDS
    assert check_env_id(ENV_ID) == ENV_ID
    assert check_env_ids([ENV_ID, "bot_env/Scenario4-v0"]) == [ENV_ID, "bot_env/Scenario4-v0"]
    assert ENV_ID not in check_env_ids("all")  # 'all' stays the paper's four
    with pytest.raises(ConfigError, match=r"Scenario5-v0"):  # the error lists it as allowed
        check_env_id("bot_env/Scenario6-v0")


def test_config_differs_from_scenario4_only_in_the_hiding_keys():
    s4 = leaves(read_scenario_dict("scenario4"))
    s5 = leaves(read_scenario_dict("scenario5"))
    assert s4.keys() == s5.keys()
    differing = {k for k in s4 if s4[k] != s5[k]}
    assert differing == set(CHANGED)
    for k, v in CHANGED.items():
        if v is not None:
            assert s5[k] == v, k


def test_figure_of_merit_and_hide_band():
    s4 = load_scenario("scenario4")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s5 = load_scenario("scenario5")
    sl = s5.carrier.source_level
    assert sl == s4.carrier.source_level == 130.0
    fom4 = float(s4.target_sonar.signal_excess(sl, 0.0))  # SE at TL = 0 dB is the FOM
    fom5 = float(s5.target_sonar.signal_excess(sl, 0.0))
    assert (fom4, fom5) == (60.0, 80.0)
    hide = s5.cost.hide
    # heard (C^S below the figure of merit): no discount; 10 dB beyond it: epsilon
    np.testing.assert_allclose(
        hide(np.array([70.0, 80.0, 85.0, 90.0, 120.0])), [1.0, 1.0, 0.55, 0.1, 0.1]
    )
    assert s5.carrier.radiated_frequency == s4.carrier.radiated_frequency == 100.0


def test_gymnasium_check_env_passes_without_warnings():
    env = gym.make(ENV_ID)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=INFEASIBLE_WARNING)
        gym_check_env(env.unwrapped, skip_render_check=True)


def counter_detection_share(env, seeds):
    """Mean over the controlled steps of the seeded no-control episodes of counter_detected."""
    hits = []
    for seed in seeds:
        _, info = env.reset(seed=seed)
        done = False
        while not done:
            _, _, term, trunc, info = env.step(env.unwrapped.lattice.zero_action)
            done = term or trunc
            hits.append(bool(info["counter_detected"][0]))
    return float(np.mean(hits))


def test_the_carrier_on_its_nominal_course_is_heard():
    seeds = range(1000, 1005)
    share5 = counter_detection_share(gym.make(ENV_ID), seeds)
    again = counter_detection_share(gym.make(ENV_ID), seeds)
    assert share5 == again  # deterministic with seeds
    assert 0.0 < share5 < 1.0
    assert counter_detection_share(gym.make("bot_env/Scenario4-v0"), seeds) < share5
