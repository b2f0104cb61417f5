"""The planner features' kernels and class (bot_env/sim/features.py), fast, against numpy.

Coarse acoustics (cheap fields, built once per process); the kernels also on synthetic
fields. mutmut runs these for the class's methods and ``scripts/mutate_kernels.py`` for the
kernels and the module constants, with numba's JIT off (docs/validation.md, "Mutation
testing"). ``test_features.py`` checks the option through the envs.
"""

from __future__ import annotations

import functools
import zlib

import numpy as np
import pytest

from bot_env.acoustics.kernels import pair_costs_kernel
from bot_env.envs.bot_env import load_mission
from bot_env.sim.features import (
    OBSERVATION_FEATURES,
    PLANNER_DRAWS,
    PlannerFeatures,
    check_observation_features,
    feature_bounds,
    make_features,
    mean_costs_kernel,
    next_target_xy,
    psd_cholesky,
    row_mean,
)
from bot_env.validation import ConfigError

COARSE = {
    "fields": {
        "grid": {"range_step": 1000.0, "depth_step": 50.0},
        "solver": {"dr_wavelengths": 30.0, "dz_wavelengths": 0.25},
    },
    "horizon_steps": 3,
}


@functools.cache
def _mission(name: str):
    """A coarse mission, built once per process (a forked mutant's tests reuse it)."""
    return load_mission(name, COARSE)


def _packed(rng, k: int, hide: bool):
    """Synthetic packed fields (K, Z, R) on a 100 m x 50 m grid to 1 km, and a cost."""
    cw = rng.uniform(40.0, 120.0, (k, 9, 11))
    cs = rng.uniform(40.0, 120.0, (k, 9, 11))
    grid = np.array([100.0, 50.0, 1000.0, 400.0])
    weights = rng.uniform(0.2, 1.0, k)
    hide_p = np.array([1.0, 0.1, 70.0, -0.9 / 40.0]) if hide else np.zeros(4)
    return cw, cs, grid, rng.uniform(0.0, 1e-3, k), rng.uniform(0.0, 1e-3, k), weights, hide_p


# ------------------------------------------------------------------------ kernels


def test_psd_cholesky_of_the_symmetric_part_and_zero_pivots():
    rng = np.random.default_rng(0)
    for _ in range(20):
        a = rng.normal(size=(4, 4)) * rng.uniform(0.1, 1e3, 4)
        c = a @ a.T + 1e-3 * np.eye(4)
        skew = rng.normal(size=(4, 4))
        got = psd_cholesky(c + (skew - skew.T))  # only the symmetric part is factored
        np.testing.assert_allclose(got, np.linalg.cholesky(c), rtol=1e-9, atol=1e-9)
        assert not np.triu(got, 1).any()  # lower triangular: exact zeros above
    np.testing.assert_array_equal(
        psd_cholesky(np.diag([4.0, 0.0, 9.0, 0.0])), np.diag([2, 0, 3, 0])
    )
    # a rank-1 covariance v v^T: L = [v / 1, 0, 0, 0] up to rounding (the other pivots are
    # rounding residues, at most 1e-12 of their diagonal, so their columns are zero)
    v = np.array([3.0, 1.0, -2.0, 0.5])
    got = psd_cholesky(np.outer(v, v))
    np.testing.assert_allclose(got[:, 0], v, rtol=1e-12)
    np.testing.assert_array_equal(got[:, 1:], np.zeros((4, 3)))
    # a pivot just above the tolerance is kept: diag(1, 1e-10) is factored exactly
    np.testing.assert_allclose(
        psd_cholesky(np.diag([1.0, 1e-10, 1.0, 1.0])), np.diag([1.0, 1e-5, 1.0, 1.0]), rtol=1e-12
    )


def test_next_target_xy_is_f_of_m_plus_l_z_plus_g_eps():
    rng = np.random.default_rng(1)
    n, k, s = 3, 2, 5
    mean = rng.normal(0.0, 1e3, (n, k, 4))
    a = rng.normal(size=(n, k, 4, 4)) * 30.0
    cov = a @ np.swapaxes(a, -1, -2) + np.eye(4)
    z0, eps = rng.standard_normal((s, k, 4)), rng.standard_normal((s, k, 2))
    f = rng.normal(size=(k, 4, 4))
    g = rng.normal(size=(k, 4, 2))
    got = next_target_xy(mean, cov, z0, eps, f, g)
    assert got.shape == (n, s, k, 2)
    for i in range(n):
        for q in range(k):
            root = np.linalg.cholesky(cov[i, q])
            for d in range(s):
                w1 = f[q] @ (mean[i, q] + root @ z0[d, q]) + g[q] @ eps[d, q]
                np.testing.assert_allclose(got[i, d, q], w1[[0, 2]], rtol=1e-9, atol=1e-6)


@pytest.mark.parametrize("hide", [False, True])
def test_mean_costs_are_the_mean_pair_cost_of_each_move(hide):
    rng = np.random.default_rng(2)
    n, a_n, s, k = 3, 4, 6, 2
    packed = _packed(rng, k, hide)
    positions = rng.uniform([-600, -600, 20], [600, 600, 380], (n, 3))
    offsets = rng.uniform(-100.0, 100.0, (a_n, 3))
    xy = rng.uniform(-800.0, 800.0, (n, s, k, 2))
    got = mean_costs_kernel(positions, offsets, xy, *packed)
    assert got.shape == (n, a_n)
    for i in range(n):
        costs = pair_costs_kernel(positions[i] + offsets, xy[i], *packed)
        np.testing.assert_allclose(got[i], costs.mean(axis=1), rtol=1e-12)


def test_row_mean_sums_in_order():
    values = np.array([1e16, 1.0, -1e16, 3.0])
    assert row_mean(values) == ((((0.0 + 1e16) + 1.0) - 1e16) + 3.0) / 4
    assert row_mean(np.array([2.0, 4.0, 9.0])) == 5.0


# ------------------------------------------------------------------------ constants, checks


def test_the_option_values_and_bounds():
    assert OBSERVATION_FEATURES == ("planner",)
    assert check_observation_features(None) is None
    assert check_observation_features("planner") == "planner"
    for bad in ("plan", "", 1, ("planner",)):
        with pytest.raises(
            ConfigError, match=r"^observation_features: got .*allowed: None or 'planner'"
        ):
            check_observation_features(bad)
    low, high = feature_bounds("planner", 6)
    np.testing.assert_array_equal(low, np.zeros(6))
    np.testing.assert_array_equal(high, np.full(6, 5.0))  # dB / 100: [0, 500 dB]
    low, high = feature_bounds(None, 6)
    assert low.shape == high.shape == (0,)
    with pytest.raises(ConfigError):
        feature_bounds("x", 6)


def test_the_draws_are_16_normals_seeded_by_the_scenario_name():
    """docs/scenarios.md: 16 common draws of (z0, eps) from a generator of the scenario's name
    (0x91A7 and its CRC-32), so that the features of a scenario never change between runs."""
    mission = _mission("scenario2")
    feats = PlannerFeatures(mission)
    assert PLANNER_DRAWS == 16
    rng = np.random.default_rng([0x91A7, zlib.crc32(b"scenario2")])
    z = rng.standard_normal((16, 2, 6))
    np.testing.assert_array_equal(feats.z0, z[:, :, :4])
    np.testing.assert_array_equal(feats.eps, z[:, :, 4:])
    assert feats.z0.flags.c_contiguous and feats.eps.flags.c_contiguous
    assert make_features(None, mission) is None
    made = make_features("planner", mission)
    assert isinstance(made, PlannerFeatures) and made.z0.shape == (16, 2, 4)
    np.testing.assert_array_equal(made.z0, feats.z0)
    assert PlannerFeatures(mission, n_draws=3).eps.shape == (3, 2, 2)


# ------------------------------------------------------------------------ the class


def test_priors_are_the_ncv_moments_at_every_time():
    mission = _mission("scenario2")
    feats = PlannerFeatures(mission)
    steps = mission.total_steps
    assert feats.prior_mean.shape == (steps + 1, 2, 4)
    for q, (t, model) in enumerate(
        zip(mission.scenario.targets, mission.target_models, strict=True)
    ):
        for s in range(steps + 1):
            m, c = model.moments(t.initial_mean, t.initial_cov, s)
            np.testing.assert_allclose(feats.prior_mean[s, q], m, rtol=1e-13, atol=1e-9)
            np.testing.assert_allclose(feats.prior_cov[s, q], c, rtol=1e-13, atol=1e-9)
    assert feats.n_targets == 2 and feats.n_actions == mission.lattice.n_actions


def test_applied_actions_are_the_nearest_feasible_moves():
    mission = _mission("scenario3")
    feats, lat = PlannerFeatures(mission), mission.lattice
    rng = np.random.default_rng(1)
    masks = rng.random((40, lat.n_actions)) < rng.uniform(0.05, 1.0, (40, 1))
    masks[masks.sum(axis=1) == 0, 7] = True
    masks[:3] = True
    got = feats.applied_actions(masks)
    assert got.dtype == np.int64 or got.dtype == np.intp
    for i, mask in enumerate(masks):
        assert got[i].tolist() == [lat.nearest_feasible(a, mask) for a in range(lat.n_actions)]


def _independent_costs(mission, feats, position, t, mask, mean, cov, known):
    """The expected next-step cost (dB, (A,)) of each action, written out: numpy's Cholesky
    (zero for a zero covariance), the prior law without a track, F and K sigma_eps, the move
    the lattice applies, World.pair_costs and numpy's mean."""
    lat = mission.lattice
    xy = np.empty((feats.z0.shape[0], mission.n_targets, 2))
    for q, model in enumerate(mission.target_models):
        if known[q]:
            m, c = mean[q], cov[q]
        else:
            law = mission.scenario.targets[q]
            m, c = model.moments(law.initial_mean, law.initial_cov, min(t, mission.total_steps))
        root = np.zeros((4, 4)) if not c.any() else np.linalg.cholesky(c)
        w0 = m + feats.z0[:, q, :] @ root.T
        w1 = w0 @ model.transition.T + feats.eps[:, q, :] @ (model.noise_gain * model.sigma_eps).T
        xy[:, q] = w1[:, [0, 2]]
    applied = [lat.nearest_feasible(a, mask) for a in range(lat.n_actions)]
    positions = position + mission.nominal_displacement(t) + lat.offsets[applied]
    return mission.world.pair_costs(positions, xy).mean(axis=1)


@pytest.mark.parametrize("name", ["scenario2", "scenario4"])
def test_expected_costs_and_features_equal_an_independent_computation(name):
    """Rows at different times (the last one past the end), known and unknown targets,
    masked moves; the features are the costs in dB / 100; fields that do not pack give the
    same costs (World.pair_costs row by row)."""
    mission = _mission(name)
    feats = PlannerFeatures(mission)
    k, a_n, steps = mission.n_targets, mission.lattice.n_actions, mission.total_steps
    rng = np.random.default_rng(5)
    n = 4
    t = np.array([0, 1, steps - 1, steps + 2])
    start = np.asarray(mission.scenario.carrier.position, dtype=float)
    positions = start + rng.uniform(-200.0, 200.0, (n, 3)) * [1, 1, 0.2]
    mean = np.empty((n, k, 4))
    for q, law in enumerate(mission.scenario.targets):
        mean[:, q] = law.initial_mean + rng.normal(0.0, [300, 1, 300, 1], (n, 4))
    a = rng.normal(size=(n, k, 4, 4)) * np.array([200.0, 1.0, 200.0, 1.0])[:, None]
    cov = a @ np.swapaxes(a, -1, -2) + np.eye(4)
    cov[0] = 0.0  # a known state: no spread
    known = rng.random((n, k)) < 0.6
    known[0] = True  # a known state (zero covariance)
    known[1] = False
    known[3] = False  # past the end: the prior of the last time index
    if name == "scenario2":  # known initial states: a prior after t = 0 is singular, so
        known = np.repeat(
            t[:, None] > 0, k, axis=1
        )  # numpy's Cholesky fails (psd_cholesky's zero pivots)
    masks = rng.random((n, a_n)) < 0.6
    masks[:, mission.lattice.zero_action] = True
    masks[2] = True
    got = feats.expected_costs(positions, t, masks, mean, cov, known)
    assert got.shape == (n, a_n)
    for i in range(n):
        want = _independent_costs(
            mission, feats, positions[i], int(t[i]), masks[i], mean[i], cov[i], known[i]
        )
        np.testing.assert_allclose(got[i], want, rtol=1e-9, err_msg=f"row {i}")
    np.testing.assert_array_equal(feats.features(positions, t, masks, mean, cov, known), got / 100)
    world = mission.world
    saved = world.__dict__.get("_packed", "absent")
    try:
        world._packed = None  # what packed_fields caches when the fields do not pack
        unpacked = PlannerFeatures(mission).expected_costs(positions, t, masks, mean, cov, known)
    finally:
        if saved == "absent":
            del world.__dict__["_packed"]
        else:
            world._packed = saved
    np.testing.assert_allclose(unpacked, got, rtol=1e-9)
