"""The env's physics pinned to its definitions, written out in the test.

* Counter-detection (scenario 5, where the target's towed array can hear the carrier): ``C^S``
  is the carrier's field at its radiated frequency (100 Hz, source at the target's depth by
  reciprocity) looked up at the carrier-target range and the carrier's depth, and the target
  hears the carrier when its signal excess SL - C^S - (NL - DI) - DT is positive, with
  scenario 5's numbers (configs/scenarios/scenario5.yaml, bot_env/acoustics/sonar.py).
* Motion: the carrier's next position is its position plus the step's nominal displacement
  plus the lattice offset of the *applied* action (the requested one, or its replacement), in
  scenario 1 (depth moves only) and scenario 3 (3-D moves, a manoeuvring nominal course).
"""

from __future__ import annotations

import itertools

import gymnasium as gym
import numpy as np
import pytest

# scenario 5: the carrier's tonal (scenario 3's carrier) and the target's sonar
CARRIER_SOURCE_LEVEL = 130.0  # dB re 1 uPa^2 @ 1 m
CARRIER_FREQUENCY = 100.0  # Hz
TARGET_DEPTH = 300.0  # m
TARGET_NOISE_LEVEL = 70.0  # dB re 1 uPa^2 at 100 Hz
TARGET_DI = 18.0  # dB
TARGET_DT = -2.0  # dB: a figure of merit of 130 - 70 + 18 + 2 = 80 dB


def _random_steps(env: gym.Env, seed: int, n: int, feasible: bool = True) -> list[dict]:
    """The infos of a reset and ``n`` steps of random actions (feasible ones, or any).

    Any: the first request is the move furthest up, then any action at random.
    """
    rng = np.random.default_rng(seed)
    _, info = env.reset(seed=seed)
    infos = [info]
    up = int(np.argmin(env.unwrapped.lattice.offsets[:, 2]))
    for k in range(n):
        if feasible:
            action = int(rng.choice(np.flatnonzero(info["action_mask"])))
        else:
            action = up if k == 0 else int(rng.integers(env.action_space.n))
        _, _, term, trunc, info = env.step(action)
        infos.append(info)
        if term or trunc:
            break
    return infos


def test_counter_detection_is_the_target_sonars_signal_excess_on_the_carriers_field():
    env = gym.make("bot_env/Scenario5-v0", horizon_steps=8)
    base = env.unwrapped
    infos = _random_steps(env, seed=4, n=8)
    field = base.world.cs_fields[0]
    assert field.frequency == CARRIER_FREQUENCY and field.source_depth == TARGET_DEPTH
    rec = base.privileged().episode_record()
    carrier, target = rec.carrier, rec.targets[:, 0]
    r = np.hypot(target[:, 0] - carrier[:, 0], target[:, 2] - carrier[:, 1])  # m
    cs = field.tl(r, carrier[:, 2])
    se = CARRIER_SOURCE_LEVEL - cs - (TARGET_NOISE_LEVEL - TARGET_DI) - TARGET_DT
    np.testing.assert_allclose(rec.cs[:, 0], cs, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(rec.counter_detected[:, 0], se > 0)
    assert 0 < np.count_nonzero(se > 0) < se.size  # both cases occur
    assert np.min(np.abs(se)) > 1e-6  # no step on the edge
    # the step infos are the record's last rows
    steps = slice(rec.controlled.size - len(infos), None)
    np.testing.assert_allclose([i["cost_terms"]["C_S"][0] for i in infos], cs[steps], atol=1e-9)
    np.testing.assert_array_equal([i["counter_detected"][0] for i in infos], (se > 0)[steps])
    np.testing.assert_allclose([i["counter_signal_excess"][0] for i in infos], se[steps], atol=1e-9)
    env.close()


# scenario 3 with control from step 8: its turns at steps 10-11 (and 20) come under control
SET_UPS = [("bot_env/Scenario1-v0", {}), ("bot_env/Scenario3-v0", {"prefix_steps": 8})]


@pytest.mark.filterwarnings(
    r"ignore:BOTEnv. action \d+ .* is infeasible:RuntimeWarning"
)  # the replacements
@pytest.mark.parametrize(("env_id", "overrides"), SET_UPS)
@pytest.mark.parametrize("feasible", [True, False])
def test_next_position_is_position_plus_nominal_plus_the_applied_offset(
    env_id, overrides, feasible
):
    # any action from 45 m, 25 m below the surface margin: moves up by 50 m are replaced
    start = {} if feasible else {"carrier": {"position": [0.0, 0.0, 45.0]}}
    env = gym.make(env_id, horizon_steps=12, **overrides, **start)
    base = env.unwrapped
    nominal, offsets = base.mission.nominal, base.lattice.offsets
    infos = _random_steps(env, seed=5, n=12, feasible=feasible)
    assert len(infos) == 13
    for before, after in itertools.pairwise(infos):
        t = before["time_index"]
        assert after["time_index"] == t + 1
        moved = before["carrier_position"] + nominal[t] + offsets[after["applied_action"]]
        np.testing.assert_allclose(after["carrier_position"], moved, rtol=0, atol=1e-9)
    if overrides:  # the nominal displacement changes between the steps tested
        times = [i["time_index"] for i in infos[:-1]]
        assert np.ptp(nominal[times], axis=0).max() > 1.0
    applied = [i["applied_action"] for i in infos[1:]]
    assert len(set(applied)) > 1  # not one move repeated
    if not feasible:  # some requests were replaced: the applied move is the one made
        assert any(i["action_replaced"] for i in infos[1:])
        assert any(i["requested_action"] != i["applied_action"] for i in infos[1:])
    env.close()
