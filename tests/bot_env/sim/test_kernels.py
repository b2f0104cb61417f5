"""The simulator's bookkeeping kernels against the model objects' own rules, row by row."""

from __future__ import annotations

import numpy as np

import bot_env  # noqa: F401
from bot_env.envs.bot_env import load_mission
from bot_env.sim.kernels import advance_rows, clip_rows, mask_rows, velocity_rows


def _mission():
    return load_mission("scenario3", {"horizon_steps": 5})


def test_advance_applies_the_nearest_allowed_move_and_the_course():
    mission = _mission()
    lat = mission.lattice
    offsets = np.ascontiguousarray(lat.offsets, dtype=float)
    dist = np.stack([np.linalg.norm(offsets - o, axis=1) for o in offsets])
    rng = np.random.default_rng(0)
    n, a = 200, lat.n_actions
    mask = rng.random((n, a)) < 0.3
    mask[np.arange(n), rng.integers(0, a, n)] = True  # at least one move each
    requested = rng.integers(0, a, n)
    carrier = rng.normal(0, 1e3, (n, 3))
    before = carrier.copy()
    t = rng.integers(0, mission.total_steps - 1, n)
    t0 = t.copy()
    prev = np.zeros((n, 3))
    rows = rng.permutation(n)[:150]
    nominal = np.ascontiguousarray(mission.nominal, dtype=float)
    applied = advance_rows(rows, requested[rows], mask, offsets, dist, nominal, t, carrier, prev)
    for j, i in enumerate(rows):
        assert applied[j] == lat.nearest_feasible(int(requested[i]), mask[i])
        expected = before[i] + mission.nominal[t0[i]] + lat.offsets[applied[j]]
        np.testing.assert_array_equal(carrier[i], expected)
        np.testing.assert_array_equal(prev[i], before[i])
        assert t[i] == t0[i] + 1
    untouched = np.setdiff1d(np.arange(n), rows)
    np.testing.assert_array_equal(carrier[untouched], before[untouched])


def test_masks_are_the_limits_rule_at_the_end_of_the_step():
    mission = _mission()
    lim, lat = mission.limits, mission.lattice
    rng = np.random.default_rng(1)
    n = 300
    lo, hi = lim.box
    # positions near and beyond the box's faces, so both outcomes occur
    carrier = rng.uniform(lo - 300.0, hi + 300.0, (n, 3))
    t = rng.integers(0, mission.total_steps + 3, n)  # past the end: the last step's course
    mask = np.zeros((n, lat.n_actions), dtype=bool)
    none = np.zeros(n, dtype=bool)
    rows = np.arange(n)
    nominal = np.ascontiguousarray(mission.nominal, dtype=float)
    offsets = np.ascontiguousarray(lat.offsets, dtype=float)
    mask_rows(rows, carrier, t, nominal, offsets, lo, hi, mask, none)
    for i in range(n):
        d = mission.nominal[min(t[i], mission.total_steps - 1)]
        np.testing.assert_array_equal(mask[i], lim.feasible(carrier[i] + d + lat.offsets))
    np.testing.assert_array_equal(none, ~mask.any(axis=1))
    assert none.any() and mask.any()


def test_clip_and_velocity():
    rng = np.random.default_rng(2)
    values = rng.normal(0, 3, (50, 7))
    low, high = np.full(7, -2.0, np.float32), np.full(7, 2.5, np.float32)
    low[3] = -np.inf  # an unbounded column is never clipped below
    out, bad = clip_rows(values, low, high)
    ref = np.clip(values.astype(np.float32), low, high)
    np.testing.assert_array_equal(out, ref)
    assert out.dtype == np.float32
    np.testing.assert_array_equal(bad, (ref != values.astype(np.float32)).any(axis=0))
    carrier, prev = rng.normal(0, 1e3, (4, 3)), rng.normal(0, 1e3, (4, 3))
    t = np.array([0, 3, 1, 0])
    v = velocity_rows(np.arange(4), t, carrier, prev, np.array([60.0, -30.0, 0.0]), 60.0)
    for i in range(4):
        expected = [1.0, -0.5] if t[i] == 0 else (carrier[i, :2] - prev[i, :2]) / 60.0
        np.testing.assert_array_equal(v[i], expected)
