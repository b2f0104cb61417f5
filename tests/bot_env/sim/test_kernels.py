"""The simulator's bookkeeping kernels against the model objects' own rules, row by row.

Fast (coarse acoustics: only the geometry matters; synthetic fields for the losses), so that
``scripts/mutate_kernels.py`` runs them for each mutant of the kernels with numba's JIT off
(docs/validation.md, "Mutation testing").
"""

from __future__ import annotations

import functools

import numpy as np

import bot_env  # noqa: F401
from bot_env.acoustics.kernels import state_losses_kernel
from bot_env.envs.bot_env import load_mission
from bot_env.sim.kernels import (
    advance_rows,
    clip_rows,
    estimates_rows,
    losses_rows,
    mask_rows,
    velocity_rows,
)

COARSE = {
    "fields": {
        "grid": {"range_step": 1000.0, "depth_step": 50.0},
        "solver": {"dr_wavelengths": 30.0, "dz_wavelengths": 0.25},
    },
    "horizon_steps": 5,
}


@functools.cache
def _mission():
    """Scenario 3's geometry (coarse acoustics), built once per process."""
    return load_mission("scenario3", COARSE)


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
    nominal = rng.normal(0.0, 300.0, (mission.total_steps, 3))  # with vertical steps
    applied = advance_rows(rows, requested[rows], mask, offsets, dist, nominal, t, carrier, prev)
    for j, i in enumerate(rows):
        assert applied[j] == lat.nearest_feasible(int(requested[i]), mask[i])
        expected = before[i] + nominal[t0[i]] + lat.offsets[applied[j]]
        np.testing.assert_array_equal(carrier[i], expected)
        np.testing.assert_array_equal(prev[i], before[i])
        assert t[i] == t0[i] + 1
    untouched = np.setdiff1d(np.arange(n), rows)
    np.testing.assert_array_equal(carrier[untouched], before[untouched])


def test_masks_are_the_limits_rule_at_the_end_of_the_step():
    """(p + d_t) + a inside the limits, in place, for a course with vertical and horizontal
    steps (the kernel's contract; shipped courses are level) and carriers near each face of
    the box, so that every component of every move decides some masks."""
    mission = _mission()
    lim, lat = mission.limits, mission.lattice
    rng = np.random.default_rng(1)
    n = 600
    lo, hi = lim.box
    steps = mission.total_steps
    nominal = rng.normal(0.0, 40.0, (steps, 3))
    carrier = np.empty((n, 3))
    carrier[:, :2] = rng.uniform(lo[:2] + 500.0, hi[:2] - 500.0, (n, 2))
    carrier[:, 2] = rng.uniform(lo[2], hi[2], n)
    for i in range(n):  # one coordinate within 200 m of a face
        axis, face = i % 3, (lo, hi)[(i // 3) % 2]
        carrier[i, axis] = face[axis] + rng.uniform(-200.0, 200.0)
    t = rng.integers(0, steps + 3, n)  # past the end: the last step's course
    t[:20] = steps - 1
    mask = np.zeros((n, lat.n_actions), dtype=bool)
    none = np.zeros(n, dtype=bool)
    rows = np.arange(n)
    offsets = np.ascontiguousarray(lat.offsets, dtype=float)
    mask_rows(rows, carrier, t, nominal, offsets, lo, hi, mask, none)
    for i in range(n):
        d = nominal[min(t[i], steps - 1)]
        np.testing.assert_array_equal(mask[i], lim.feasible(carrier[i] + d + lat.offsets))
    np.testing.assert_array_equal(none, ~mask.any(axis=1))
    assert none.any() and mask.any() and (mask.any(axis=1) & ~mask.all(axis=1)).sum() > 100


def test_clip_and_velocity():
    rng = np.random.default_rng(2)
    values = rng.normal(0, 3, (50, 7))
    values[:, 5:] = rng.uniform(-1.9, 2.4, (50, 2))  # two columns never clipped
    low, high = np.full(7, -2.0, np.float32), np.full(7, 2.5, np.float32)
    low[3] = -np.inf  # an unbounded column is never clipped below
    out, bad = clip_rows(values, low, high)
    ref = np.clip(values.astype(np.float32), low, high)
    np.testing.assert_array_equal(out, ref)
    assert out.dtype == np.float32
    np.testing.assert_array_equal(bad, (ref != values.astype(np.float32)).any(axis=0))
    assert bad.dtype == np.bool_ and bad[:5].all() and not bad[5:].any()
    carrier, prev = rng.normal(0, 1e3, (4, 3)), rng.normal(0, 1e3, (4, 3))
    t = np.array([0, 3, 1, 0])
    v = velocity_rows(np.arange(4), t, carrier, prev, np.array([60.0, -30.0, 0.0]), 60.0)
    for i in range(4):
        expected = [1.0, -0.5] if t[i] == 0 else (carrier[i, :2] - prev[i, :2]) / 60.0
        np.testing.assert_array_equal(v[i], expected)


def _packed(rng, k, hide):
    """Synthetic packed fields (K, Z, R) on a 100 m x 50 m grid to 1 km, and a cost."""
    cw = rng.uniform(40.0, 120.0, (k, 9, 11))
    cs = rng.uniform(40.0, 120.0, (k, 9, 11))
    grid = np.array([100.0, 50.0, 1000.0, 400.0])
    weights = rng.uniform(0.2, 1.0, k)
    # (use_hide, epsilon, low_db, slope): the detection cost's has use_hide 0 only
    hide_p = np.array([1.0 if hide else 0.0, 0.1, 70.0, -0.9 / 40.0])
    return cw, cs, grid, rng.uniform(0.0, 1e-3, k), rng.uniform(0.0, 1e-3, k), weights, hide_p


def test_losses_of_each_episode_now_and_the_hide_factor():
    """Episode i's carrier against its targets' (x, y) = columns 0 and 2 of their state at its
    own time t_i; the hide factor f(C^S) = clip(1 + slope (C^S - low), epsilon, 1) (ones for
    the detection cost); a position that is not finite is reported."""
    rng = np.random.default_rng(3)
    n_all, steps, k = 7, 6, 2
    carrier = rng.uniform([-600, -600, 20], [600, 600, 380], (n_all, 3))
    targets = rng.uniform(-900.0, 900.0, (n_all, steps + 1, k, 4))
    t = rng.integers(0, steps + 1, n_all)
    rows = np.array([5, 1, 6, 2])
    for hide in (False, True):
        packed = _packed(rng, k, hide)
        cw, cs, factor, cost, finite = losses_rows(rows, t, carrier, targets, *packed)
        assert finite and cw.shape == cs.shape == factor.shape == (4, k) and cost.shape == (4,)
        for j, i in enumerate(rows):
            xy = targets[i, t[i]][:, [0, 2]]
            w, s, c, ok = state_losses_kernel(carrier[i][None], xy[None], *packed)
            np.testing.assert_array_equal(cw[j], w[0])
            np.testing.assert_array_equal(cs[j], s[0])
            np.testing.assert_array_equal(cost[j], c[0])
            if hide:
                eps, low, slope = packed[6][1:]
                want = np.clip(1.0 + slope * (s[0] - low), eps, 1.0)
                np.testing.assert_allclose(factor[j], want, rtol=1e-12)
            else:
                np.testing.assert_array_equal(factor[j], np.ones(k))
        if hide:
            assert (factor < 1.0).any() and (factor > 0.1).any()
    bad = carrier.copy()
    bad[1, 2] = np.nan
    assert not losses_rows(rows, t, bad, targets, *packed)[4]
    assert losses_rows(rows[[0, 2]], t, bad, targets, *packed)[4]  # episode 1 not asked


def test_estimates_are_the_tracks_or_zeros_identity_and_nan():
    rng = np.random.default_rng(4)
    n_all, k = 5, 3
    initialized = rng.random((n_all, k)) < 0.5
    initialized[0] = [True, False, True]
    mean = rng.normal(0.0, 1e3, (n_all, k, 5))
    cov = rng.normal(0.0, 10.0, (n_all, k, 5, 5))
    rows = np.array([3, 0, 4])
    mean4, cov4, known, mean5, cov5 = estimates_rows(rows, initialized, mean, cov)
    assert mean4.shape == (3, k, 4) and cov4.shape == (3, k, 4, 4) and known.dtype == np.bool_
    assert mean5.shape == (3, k, 5) and cov5.shape == (3, k, 5, 5)
    for j, i in enumerate(rows):
        for q in range(k):
            assert known[j, q] == initialized[i, q]
            if initialized[i, q]:
                np.testing.assert_array_equal(mean4[j, q], mean[i, q, :4])
                np.testing.assert_array_equal(cov4[j, q], cov[i, q, :4, :4])
                np.testing.assert_array_equal(mean5[j, q], mean[i, q])
                np.testing.assert_array_equal(cov5[j, q], cov[i, q])
            else:
                np.testing.assert_array_equal(mean4[j, q], np.zeros(4))
                np.testing.assert_array_equal(cov4[j, q], np.eye(4))
                assert np.isnan(mean5[j, q]).all() and np.isnan(cov5[j, q]).all()
