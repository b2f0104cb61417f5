"""Issue 13: a mission that runs out of feasible moves holds course, it never raises.

The acoustics are coarse (cheap fields; the spaces are the shipped scenarios'): only the
carrier's geometry matters here.
"""

import dataclasses
import itertools
import warnings

import numpy as np
import pytest

from bot_env.envs.bot_env import BOTEnv
from bot_env.scenario import load_scenario

COARSE = {
    "fields": {
        "grid": {"range_step": 1000.0, "depth_step": 50.0},
        "solver": {"dr_wavelengths": 30.0, "dz_wavelengths": 0.25},
    }
}
#: scenario 3 heading north 2 km west of the area's east edge, turning east at time index 40:
#: the nominal course stays inside (it is checked at load), but a carrier that spent its moves
#: going east reaches the edge before the turn, and then no move can hold it inside
EDGE = {
    **COARSE,
    "area": {"x": [-20000.0, 2000.0], "y": [-40000.0, 40000.0]},
    "carrier": {
        "heading_deg": 0.0,
        "manoeuvres": [{"start_step": 40, "duration_steps": 1, "turn_rate_deg_per_step": 90.0}],
    },
}
NO_MOVE = r"BOTEnv: no feasible move at time index \d+"


def run(env, action_of, seed):
    """One episode; returns the (info, reward) of every step."""
    _, info = env.reset(seed=seed)
    out, done = [(info, 0.0)], False
    while not done:
        _, reward, done, trunc, info = env.step(action_of(info))
        assert not trunc
        out.append((info, reward))
    return out


def east(env):
    index = env.lattice.offset_to_index(np.array([100.0, 0.0, 0.0]))
    return lambda info: index


def test_env_holds_course_flags_and_warns_once_per_episode():
    env = BOTEnv("scenario3", **EDGE)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        episodes = [run(env, east(env), seed) for seed in (0, 1)]
    no_move = [w for w in caught if "no feasible move" in str(w.message)]
    assert len(no_move) == 2  # once per episode
    for steps in episodes:
        flags = [info["no_feasible_move"] for info, _ in steps]
        assert any(flags) and not flags[0] and not flags[-1]  # the last step has no next move
        assert all(isinstance(f, bool) for f in flags)
        for info, reward in steps:
            assert np.isfinite(reward) and np.isfinite(info["cost"])
            assert info["action_mask"].any()
        for (before, _), (after, _) in itertools.pairwise(steps):
            if before["no_feasible_move"]:
                # the applied move is one of the holding moves: the one pushing back west
                mission, t = env.mission, before["time_index"]
                hold = mission.holding_moves(before["carrier_position"], t)
                np.testing.assert_array_equal(before["action_mask"], hold)
                assert hold[after["applied_action"]]
                assert env.lattice.offsets[after["applied_action"]][0] == -100.0


def test_no_feasible_move_is_false_in_the_shipped_scenarios():
    env = BOTEnv("scenario3", **COARSE, horizon_steps=5)
    rng = np.random.default_rng(0)
    steps = run(env, lambda info: int(rng.choice(np.flatnonzero(info["action_mask"]))), 0)
    assert not any(info["no_feasible_move"] for info, _ in steps)


@pytest.mark.filterwarnings("ignore:BOTEnv. action .* is infeasible:RuntimeWarning")
@pytest.mark.parametrize("policy", ["zero", "deepest"])
def test_a_hand_built_scenario_past_the_area_runs_to_its_end(policy):
    """Was: scenario 1 with 2000 steps raised RuntimeError at step 200. Loading now refuses
    it; a Scenario built by hand skips that check, and the env holds course instead (with a
    depth-only lattice the agent keeps choosing its depth)."""
    sc = dataclasses.replace(load_scenario("scenario1", COARSE), horizon_steps=205)
    env = BOTEnv(sc)
    n = env.lattice.n_actions
    action = env.lattice.zero_action if policy == "zero" else n - 1
    with pytest.warns(RuntimeWarning, match=NO_MOVE):
        steps = run(env, lambda info: action, 0)
    assert len(steps) == 206
    flagged = [k for k, (info, _) in enumerate(steps) if info["no_feasible_move"]]
    assert flagged[0] == 200 and flagged[-1] == 204
    for info, reward in steps[1:]:
        assert np.isfinite(reward)
        assert not info["action_replaced"] or policy == "deepest"
    depths = {float(info["carrier_position"][2]) for info, _ in steps[201:]}
    if policy == "zero":
        assert depths == {300.0}
    else:
        assert max(depths) == env.mission.limits.max_depth
