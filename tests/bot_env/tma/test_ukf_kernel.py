"""The run-time UKF kernel against filterpy's UKF (the reference), and the filter bank's repairs.

The numba kernel (:mod:`bot_env.tma.ukf_kernel`) and filterpy (:mod:`bot_env.tma.ukf_filterpy`)
are different float computations of the same filter, so they are compared to rounding (1e-8
of a standard deviation); everything built on them - statuses, repairs, the divergence test -
is the bank's one code, and is compared bit for bit where only the batch differs.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from bot_env.envs.bot_env import BOTEnv
from bot_env.tma import FilterBank, TargetTracker, TMAConfig
from bot_env.tma.model import measurement_covariance, process_model, sigma_lambda, sigma_weights
from bot_env.tma.ukf_filterpy import FilterpyUKF
from bot_env.tma.ukf_kernel import (
    INPUT_NOT_PD,
    OK,
    OUTPUT_NOT_FINITE,
    OUTPUT_NOT_PD,
    RAISED,
    NumbaUKF,
)

DT = 60.0


def _kernels(cfg: TMAConfig, sigma: float = 0.003) -> tuple[NumbaUKF, FilterpyUKF]:
    f, q = process_model(cfg, DT, sigma)
    r, lam = measurement_covariance(cfg), sigma_lambda(cfg)
    wm, wc = sigma_weights(cfg)
    return (
        NumbaUKF(f, q[None], r, cfg.sound_speed, wm, wc, lam),
        FilterpyUKF(cfg, DT, f, q[None], r, lam),
    )


def _random_filters(rng, m):
    """Means (m, 5) and covariances (m, 5, 5): mostly plausible TMA states, some broken."""
    x = np.column_stack(
        [
            rng.uniform(-2e4, 2e4, m),
            rng.normal(0, 5, m),
            rng.uniform(-2e4, 2e4, m),
            rng.normal(0, 5, m),
            rng.uniform(100, 300, m),
        ]
    )
    scale = np.array([3e3, 3.0, 3e3, 3.0, 1.0])
    a = rng.normal(size=(m, 5, 5)) * scale[None, :, None]
    p = a @ a.transpose(0, 2, 1) + np.diag(scale**2 * 1e-3)
    p[::7] = -p[::7]  # not positive definite: no sigma points
    x[3::11, 0] = np.nan  # a non-finite mean: a non-finite result
    p[5::13] *= 1e12  # huge: the update may lose positive definiteness
    return x, p


def _assert_close(a_x, a_p, b_x, b_p):
    std = np.sqrt(np.abs(np.diagonal(b_p, axis1=-2, axis2=-1)))
    np.testing.assert_allclose(a_x, b_x, rtol=1e-8, atol=1e-8 * std.max())
    scale = std[..., :, None] * std[..., None, :]
    np.testing.assert_allclose(a_p / scale, b_p / scale, rtol=0, atol=1e-8)


@pytest.mark.parametrize("kind", ["predict", "update"])
def test_the_kernel_equals_filterpy_on_random_filters(kind):
    """Statuses equal (a singular S is RAISED by numba, non-finite by numpy: both repaired
    alike), results equal to rounding where accepted."""
    rng = np.random.default_rng(8)
    m = 400
    fast, ref = _kernels(TMAConfig())
    x, p = _random_filters(rng, m)
    q_index = np.zeros(m, dtype=np.int64)
    z = np.column_stack([rng.uniform(-math.pi, math.pi, m), rng.uniform(100, 300, m)])
    car = np.column_stack([rng.uniform(-5e3, 5e3, (m, 2)), rng.normal(0, 5, (m, 2))])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # numpy on NaN states
        if kind == "predict":
            rows = np.arange(m)
            got, want = (
                fast.predict_rows(x, p, rows, q_index),
                ref.predict_rows(x, p, rows, q_index),
            )
        else:
            rows = np.arange(m)
            got = fast.update_rows(x, p, rows, z, car, q_index)
            want = ref.update_rows(x, p, rows, z, car, q_index)
    same_class = {RAISED: OUTPUT_NOT_FINITE}
    s_got = np.array([same_class.get(int(s), int(s)) for s in got[2]])
    s_want = np.array([same_class.get(int(s), int(s)) for s in want[2]])
    np.testing.assert_array_equal(s_got, s_want)
    ok = s_got == OK
    _assert_close(got[0][ok], got[1][ok], want[0][ok], want[1][ok])
    seen = set(got[2].tolist())
    assert {OK, INPUT_NOT_PD} <= seen
    assert (OUTPUT_NOT_FINITE if kind == "predict" else RAISED) in seen
    assert kind == "predict" or OUTPUT_NOT_PD in seen
    if kind == "update":
        np.testing.assert_allclose(got[3][ok], want[3][ok], rtol=1e-7, atol=1e-9)


def test_a_filter_does_not_depend_on_its_batch():
    """Each row of the kernel is computed apart from the others: one batch of 300 equals 300
    batches of one, bit for bit (so the single env's filter is the vector env's)."""
    rng = np.random.default_rng(3)
    fast, _ = _kernels(TMAConfig())
    x, p = _random_filters(rng, 300)
    q_index = np.zeros(300, dtype=np.int64)
    z = np.column_stack([rng.uniform(-math.pi, math.pi, 300), rng.uniform(100, 300, 300)])
    car = np.column_stack([rng.uniform(-5e3, 5e3, (300, 2)), rng.normal(0, 5, (300, 2))])
    batch = fast.update_rows(x, p, np.arange(300), z, car, q_index)
    for j in range(300):
        one = fast.update_rows(x, p, np.array([j]), z[[j]], car[[j]], q_index)
        for a, b in zip(batch, one, strict=True):
            np.testing.assert_array_equal(a[j], b[0])


def _filter_run(seed, m, steps=60):
    """Carrier legs (m, steps + 1, 2: positions and velocities, four turns) and targets
    (m, 5: x, vx, y, vy, f0) at 5-15 km, for m filters."""
    rng = np.random.default_rng(seed)
    legs = rng.uniform(-math.pi, math.pi, (m, 5))
    heading = np.repeat(legs, steps // 5 + 1, axis=1)[:, : steps + 1]
    v = 5.0 * np.stack([np.sin(heading), np.cos(heading)], axis=-1)
    xy = np.cumsum(v * 60.0, axis=1)
    r0, b0 = rng.uniform(5e3, 15e3, m), rng.uniform(-math.pi, math.pi, m)
    target = np.column_stack(
        [r0 * np.sin(b0), rng.normal(0, 3, m), r0 * np.cos(b0), rng.normal(0, 3, m)]
    )
    target = np.column_stack([target, rng.uniform(100, 300, m)])
    return rng, xy, v, target


@pytest.mark.parametrize("seed", [0, 1])
def test_the_bank_equals_filterpy_per_episode(seed):
    """A bank of 4 filters over 60 steps with measurement gaps, numba kernel against filterpy
    kernel: to 1e-8 at every step, with the same repair counts."""
    m = 4
    cfg = TMAConfig(sigma_eps=0.004, kernel="numba")
    rng, xy, v, truth = _filter_run(seed, m)
    fast = FilterBank(cfg, DT, [None], m)
    ref = FilterBank(TMAConfig(**{**cfg.to_dict(), "kernel": "filterpy"}), DT, [None], m)
    f, _ = process_model(cfg, DT)
    rows = np.arange(m)
    for t in range(xy.shape[1]):
        car = np.concatenate([xy[:, t], v[:, t]], axis=1)
        dx, dy = truth[:, 0] - car[:, 0], truth[:, 2] - car[:, 1]
        rdot = (dx * (truth[:, 1] - car[:, 2]) + dy * (truth[:, 3] - car[:, 3])) / np.hypot(dx, dy)
        z = np.column_stack(
            [np.arctan2(dx, dy) + 0.017 * rng.normal(size=m), truth[:, 4] * (1 - rdot / 1500)]
        )
        measured = (rng.random(m) > 0.15) | (t == 0)
        for bank in (fast, ref):
            if t == 0:
                bank.initialize(rows, xy[:, t], z[:, 0], z[:, 1])
            else:
                bank.step(rows, measured, z, car)
        _assert_close(fast.mean, fast.cov, ref.mean, ref.cov)
        truth = truth @ f.T
    assert not fast.repairs.any() and not ref.repairs.any()


@pytest.mark.parametrize("scenario", ["scenario3", "scenario4", "scenario5"])
def test_the_kernel_equals_filterpy_in_every_shipped_tma_scenario(scenario):
    """A whole episode of each shipped TMA scenario, the same seed and moves: the TMA of the
    numba kernel equals filterpy's to rounding at every step."""
    envs = {k: BOTEnv(scenario, tma={"kernel": k}) for k in ("numba", "filterpy")}
    infos = {k: [env.reset(seed=11)[1]] for k, env in envs.items()}
    rng = np.random.default_rng(0)
    done = False
    while not done:
        a = int(rng.choice(np.flatnonzero(infos["numba"][-1]["action_mask"])))
        for k, env in envs.items():
            _, _, done, _, info = env.step(a)
            infos[k].append(info)
    steps = 0
    for fast, ref in zip(infos["numba"], infos["filterpy"], strict=True):
        np.testing.assert_array_equal(fast["tma_initialized"], ref["tma_initialized"])
        init = ref["tma_initialized"]
        if init.any():
            _assert_close(
                fast["tma_mean"][init],
                fast["tma_cov"][init],
                ref["tma_mean"][init],
                ref["tma_cov"][init],
            )
            steps += 1
    assert steps == len(infos["numba"]) > 20  # the prefix (22 min) runs in reset


def test_a_covariance_repair_flags_only_its_filter():
    """A non-positive-definite covariance put in with set_state is repaired at the next
    step: that filter is flagged and counted, its covariance is positive definite, and the
    bank's rows equal one-filter banks (TargetTracker) bit for bit."""
    cfg = TMAConfig(kernel="numba")
    m = 3
    bank = FilterBank(cfg, DT, [0.002], m)
    refs = [TargetTracker(cfg, DT, 0.002) for _ in range(m)]
    rows = np.arange(m)
    xy0 = np.array([[0.0, 0.0], [100.0, 0.0], [0.0, 200.0]])
    b0, f0 = np.array([0.4, 1.2, -2.0]), np.array([200.0, 210.0, 190.0])
    bank.initialize(rows, xy0, b0, f0)
    for i in range(m):
        refs[i].initialize(xy0[i], b0[i], f0[i])
    w, vecs = np.linalg.eigh(refs[0].cov)
    w[0] = -abs(w[-1]) * 1e-3
    bad = (vecs * w) @ vecs.T
    bank.set_state([0], refs[0].mean[None], bad[None])
    refs[0].set_state(refs[0].mean, bad)
    z = np.array([[0.41, 200.1], [1.21, 210.0], [-2.01, 190.1]])
    car = np.array([[0.0, 300.0, 0.0, 5.0], [100.0, 300.0, 0.0, 5.0], [0.0, 500.0, 0.0, 5.0]])
    repaired, _ = bank.step(rows, np.ones(m, dtype=bool), z, car)
    for i in range(m):
        refs[i].step(tuple(z[i]), car[i, :2], car[i, 2:])
        np.testing.assert_array_equal(bank.mean[i, 0], refs[i].mean)
        np.testing.assert_array_equal(bank.cov[i, 0], refs[i].cov)
        assert bank.repairs[i, 0] == refs[i].repairs
        assert repaired[i] == (refs[i].repairs > 0)  # none before this step
    assert repaired.tolist() == [True, False, False]
    assert np.linalg.eigvalsh(bank.cov[0, 0]).min() > 0.0


@pytest.mark.parametrize("kernel", ["numba", "filterpy"])
def test_a_singular_innovation_is_repaired(kernel):
    """R = 0, no process noise, a target due north of the carrier (bearing exactly 0) and a
    covariance so small that every sigma point has the same position: S is singular. The
    kernel says so (numba: RAISED), the bank keeps the prior with a repaired covariance, and
    both kernels end in the same state, bit for bit."""
    cfg = TMAConfig(kernel=kernel, f0_drift_std_hz=0.0, sigma_eps=0.0)
    bank = FilterBank(cfg, DT, [0.0], 1)
    if isinstance(bank.kernel, NumbaUKF):
        bank.kernel.r_cov[:] = 0.0
    else:
        for ukf in bank.kernel.ukfs:
            ukf.R = np.zeros((2, 2))
    mean, cov = np.array([5000.0, 0.0, 15000.0, 0.0, 200.0]), np.eye(5) * 1e-30
    bank.set_state([0], mean[None], cov[None])
    z, car = np.array([[0.0, 200.0]]), np.array([[5000.0, 0.0, 0.0, 0.0]])
    x_pred, p_pred = bank.mean[0, 0].copy(), bank.cov[0, 0].copy()
    one = np.zeros(1, dtype=np.int64)
    status = bank.kernel.update_rows(x_pred[None], p_pred[None], one, z, car, one)[2]
    assert status.tolist() == [RAISED]
    repaired, _ = bank.update([0], z, car)
    assert repaired.tolist() == [True] and bank.repairs[0, 0] == 1
    np.testing.assert_array_equal(bank.mean[0, 0], mean)
    assert np.all(np.isfinite(bank.cov)) and np.linalg.eigvalsh(bank.cov[0, 0]).min() > 0.0
