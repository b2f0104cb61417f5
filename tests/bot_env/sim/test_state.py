"""The episodes' draws and arrays (bot_env/sim/state.py) against their rules written out.

Fast (scenarios only, no ocean): mutmut runs these for ``state.py``'s functions and
``scripts/mutate_kernels.py`` for the ``initial_states`` kernel (docs/validation.md, "Mutation
testing").
"""

from __future__ import annotations

import dataclasses

import numpy as np

from bot_env.scenario import load_scenario
from bot_env.sim.state import (
    Belief,
    EpisodeArrays,
    EpisodeDraws,
    Outcome,
    TargetLaws,
    initial_states,
)


def test_initial_states_are_mean_plus_the_scaled_eigenvectors():
    """w0 = m_k + V_k (s_k * z) for every episode and target (numpy's matmul as reference)."""
    rng = np.random.default_rng(0)
    n, k = 6, 3
    mean = rng.normal(0.0, 1e3, (k, 4))
    vecs = rng.normal(0.0, 1.0, (k, 4, 4))
    scale = rng.uniform(0.0, 50.0, (k, 4))
    z = rng.standard_normal((n, k, 4))
    got = initial_states(mean, vecs, scale, z)
    assert got.shape == (n, k, 4)
    for i in range(n):
        for q in range(k):
            want = mean[q] + vecs[q] @ (scale[q] * z[i, q])
            np.testing.assert_allclose(got[i, q], want, rtol=1e-12, atol=1e-9)


def _targets(name="scenario2", **overrides):
    return load_scenario(name, overrides).targets


def test_target_laws_are_the_scenarios_targets():
    """Mean, eigen-decomposition of the initial covariance (negative eigenvalues clipped to 0:
    a rank-deficient law is drawn on its support), F and K sigma_eps of each target."""
    for name in ("scenario2", "scenario3"):
        targets = _targets(name)
        laws = TargetLaws.from_targets(targets)
        assert laws.mean.shape == (len(targets), 4) and laws.mean.dtype == np.float64
        for k, t in enumerate(targets):
            np.testing.assert_array_equal(laws.mean[k], t.initial_mean)
            cov = laws.vecs[k] @ np.diag(laws.scale[k] ** 2) @ laws.vecs[k].T
            np.testing.assert_allclose(cov, t.initial_cov, rtol=1e-9, atol=1e-9)
            np.testing.assert_array_equal(laws.transition[k], t.model.transition)
            np.testing.assert_array_equal(laws.gain[k], t.model.noise_gain * t.model.sigma_eps)
    assert laws.vecs.flags.c_contiguous
    targets = _targets()
    # a covariance with a zero and a tiny negative eigenvalue: its scale is 0, never NaN
    t0 = targets[0]
    flat = np.diag([4.0, 0.0, 9.0, -1e-12])
    laws = TargetLaws.from_targets([dataclasses.replace(t0, initial_cov=flat)])
    np.testing.assert_array_equal(np.sort(laws.scale[0]), [0.0, 0.0, 2.0, 3.0])


def test_draws_are_taken_in_the_documented_order():
    """Per episode, from its own generator: 4 normals per target, then the (T, K, 2)
    accelerations, the (T + 1, K, 2) measurement noise and the (T + 1, K) uniforms."""
    steps, k = 5, 2
    draws = EpisodeDraws.draw([np.random.default_rng(s) for s in (3, 4, 5)], steps, k)
    assert draws.z0.shape == (3, k, 4) and draws.eps.shape == (3, steps, k, 2)
    assert draws.meas_noise.shape == (3, steps + 1, k, 2)
    assert draws.detect_draws.shape == (3, steps + 1, k)
    for j, seed in enumerate((3, 4, 5)):
        rng = np.random.default_rng(seed)
        for q in range(k):
            np.testing.assert_array_equal(draws.z0[j, q], rng.standard_normal(4))
        np.testing.assert_array_equal(draws.eps[j], rng.standard_normal((steps, k, 2)))
        np.testing.assert_array_equal(draws.meas_noise[j], rng.standard_normal((steps + 1, k, 2)))
        np.testing.assert_array_equal(draws.detect_draws[j], rng.random((steps + 1, k)))


def test_target_paths_follow_the_ncv_law():
    """w_{t+1} = F w_t + K sigma_eps eps_t from w_0 = m + V (s * z0), written out."""
    targets = _targets("scenario3")
    laws = TargetLaws.from_targets(targets)
    steps = 4
    draws = EpisodeDraws.draw([np.random.default_rng(s) for s in (7, 8)], steps, len(targets))
    paths = draws.target_paths(laws)
    assert paths.shape == (2, steps + 1, len(targets), 4)
    for j in range(2):
        for q, t in enumerate(targets):
            vals, vecs = np.linalg.eigh(t.initial_cov)
            w = t.initial_mean + vecs @ (np.sqrt(np.clip(vals, 0, None)) * draws.z0[j, q])
            f, g = t.model.transition, t.model.noise_gain * t.model.sigma_eps
            for s in range(steps + 1):
                np.testing.assert_allclose(paths[j, s, q], w, rtol=1e-12, atol=1e-9)
                if s < steps:
                    w = f @ w + g @ draws.eps[j, s, q]


def test_zero_arrays_and_present_targets():
    s = EpisodeArrays.zeros(3, 5, 2, 7)
    expected = {
        "t": ((3,), np.int64),
        "controlled": ((3,), np.int64),
        "carrier": ((3, 3), np.float64),
        "carrier_prev": ((3, 3), np.float64),
        "targets": ((3, 6, 2, 4), np.float64),
        "meas_noise": ((3, 6, 2, 2), np.float64),
        "detect_draws": ((3, 6, 2), np.float64),
        "mask": ((3, 7), np.bool_),
        "no_feasible_move": ((3,), np.bool_),
        "detected": ((3, 2), np.bool_),
    }
    for name, (shape, dtype) in expected.items():
        value = getattr(s, name)
        assert value.shape == shape and value.dtype == dtype, name
        if name == "mask":
            assert value.all()
        else:
            assert not value.any(), name
    s.targets[:] = np.arange(s.targets.size, dtype=float).reshape(s.targets.shape)
    s.t[:] = [4, 0, 2]
    rows = np.array([2, 0])
    np.testing.assert_array_equal(s.present_targets(rows), [s.targets[2, 2], s.targets[0, 4]])


def test_outcome_replaced_and_belief_defaults():
    base = dict(
        rows=np.arange(3),
        cost=np.zeros(3),
        cw=np.zeros((3, 1)),
        cs=np.zeros((3, 1)),
        hide_factor=None,
        signal_excess=np.zeros((3, 1)),
        counter_signal_excess=np.zeros((3, 1)),
        detected=np.zeros((3, 1), bool),
        counter_detected=np.zeros((3, 1), bool),
        tma_repaired=np.zeros(3, bool),
        tma_reinitialized=np.zeros((3, 1), bool),
    )
    moved = Outcome(**base, requested=np.array([1, 2, 3]), applied=np.array([1, 0, 3]))
    np.testing.assert_array_equal(moved.replaced, [False, True, False])
    for requested, applied in ((None, None), (np.arange(3), None), (None, np.arange(3))):
        still = Outcome(**base, requested=requested, applied=applied)
        assert still.replaced.dtype == bool and not still.replaced.any()
        assert still.replaced.shape == (3,)
    b = Belief(np.zeros((1, 1, 4)), np.zeros((1, 1, 4, 4)), np.ones((1, 1), bool))
    assert b.tma_mean is None and b.tma_cov is None and b.tma_initialized is None
