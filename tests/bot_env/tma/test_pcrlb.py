"""The posterior Cramer-Rao bound: closed forms and the measurement Jacobian."""

from __future__ import annotations

import math

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter

from bot_env.models.measurement import measurement_function
from bot_env.tma import TMAConfig
from bot_env.tma.model import process_model
from bot_env.tma.pcrlb import measurement_jacobian, pcrlb_recursion, tma_pcrlb


def test_jacobian_equals_finite_differences():
    rng = np.random.default_rng(3)
    for _ in range(20):
        xy = rng.uniform(-2e4, 2e4, 2)
        state = np.array([xy[0], rng.normal(0, 5), xy[1], rng.normal(0, 5), rng.uniform(100, 400)])
        cxy, cv = rng.uniform(-1e3, 1e3, 2), rng.normal(0, 5, 2)
        jac = measurement_jacobian(state, cxy, cv, 1500.0)
        steps = np.array([1.0, 1e-3, 1.0, 1e-3, 1e-4])  # m, m/s, m, m/s, Hz
        num = np.empty((2, 5))
        for i, h in enumerate(steps):
            up, down = state.copy(), state.copy()
            up[i] += h
            down[i] -= h
            d = measurement_function(up, cxy, cv, 1500.0) - measurement_function(down, cxy, cv)
            num[:, i] = d / (2 * h)
        np.testing.assert_allclose(jac, num, rtol=1e-5, atol=1e-12)
    # vectorised over states
    states = np.tile(state, (3, 1))
    assert measurement_jacobian(states, cxy, cv).shape == (3, 2, 5)


def test_linear_gaussian_bound_is_the_kalman_covariance():
    """For a linear measurement the PCRLB recursion is the Kalman filter's covariance exactly
    (filterpy's KalmanFilter as the independent reference), missed detections included."""
    rng = np.random.default_rng(0)
    n, m, steps = 4, 2, 30
    f = np.eye(n) + 0.1 * rng.normal(size=(n, n))
    a = rng.normal(size=(n, n))
    q = 0.01 * a @ a.T + 1e-3 * np.eye(n)
    r = np.diag([0.5, 2.0])
    p0 = np.diag([10.0, 1.0, 10.0, 1.0])
    h = rng.normal(size=(steps, m, n))
    pd = (rng.random(steps) > 0.2).astype(float)
    bound = pcrlb_recursion(p0, f, q, h, r, pd)
    kf = KalmanFilter(dim_x=n, dim_z=m)
    kf.F, kf.Q, kf.R, kf.P = f, q, r, p0.copy()
    np.testing.assert_allclose(bound[0], p0)
    for k in range(1, steps):
        kf.predict()
        if pd[k]:
            kf.H = h[k]
            kf.update(np.zeros(m))
        np.testing.assert_allclose(bound[k], kf.P, rtol=1e-9, atol=1e-12)


def test_static_target_bearings_only_closed_form():
    """A static target seen from two known places on perpendicular lines of sight, one bearing
    each: the bound is diag(r1^2, r2^2) sigma_b^2 in the lines' frame (a flat prior)."""
    sigma_b = math.radians(1.0)
    r1, r2 = 4_000.0, 9_000.0
    target = np.array([0.0, 0.0, 0.0, 0.0, 300.0])
    carriers = np.array([[0.0, -r1], [-r2, 0.0]])  # due south, then due west of the target
    # position-only: take the bearing row's (x, y) columns of the Jacobian
    h = np.zeros((3, 1, 2))
    for k, c in enumerate(carriers, start=1):
        jac = measurement_jacobian(target, c, np.zeros(2))
        h[k, 0] = jac[0, [0, 2]]
    p0 = 1e14 * np.eye(2)  # (nearly) no prior information
    bound = pcrlb_recursion(
        p0, np.eye(2), np.zeros((2, 2)), h, np.array([[sigma_b**2]]), np.ones(3)
    )
    # from the south the bearing measures x (rate 1/r1), from the west y (1/r2)
    expected = np.diag([(r1 * sigma_b) ** 2, (r2 * sigma_b) ** 2])
    np.testing.assert_allclose(bound[-1], expected, rtol=1e-6, atol=1e-3)


def test_tma_bound_without_detections_is_the_prediction():
    cfg = TMAConfig()
    f, q = process_model(cfg, 60.0, 0.002)
    truth = np.tile([8000.0, -3.0, 5000.0, 1.0, 300.0], (5, 1))
    carrier = np.tile([0.0, 0.0, 5.0, 0.0], (5, 1))
    p0 = np.diag([1e6, 25.0, 1e6, 25.0, 4.0])
    bound = tma_pcrlb(truth, carrier, p0, np.zeros(5), f, q, np.diag([1e-4, 0.0025]))
    expected = p0
    for k in range(1, 5):
        expected = f @ expected @ f.T + q
        np.testing.assert_allclose(bound[k], expected, rtol=1e-12)
    with_meas = tma_pcrlb(truth, carrier, p0, np.ones(5), f, q, np.diag([1e-4, 0.0025]))
    assert np.trace(with_meas[-1][:4, :4]) < np.trace(bound[-1][:4, :4])
    with pytest.raises(ValueError, match="pd"):
        tma_pcrlb(truth, carrier, p0, np.full(5, 1.5), f, q, np.eye(2))
    with pytest.raises(ValueError, match="shapes"):
        tma_pcrlb(truth[:, :4], carrier, p0, np.ones(5), f, q, np.eye(2))


@pytest.mark.parametrize("pd", [0.25, 0.5, 0.9])
def test_partial_detection_scales_the_information(pd):
    """A static scalar seen T - 1 times with noise variance sigma^2 and detection probability
    pd, from a flat prior: the information is pd (T - 1) / sigma^2, so the bound is
    sigma^2 / (pd (T - 1)); a missed detection never adds information."""
    steps, sigma2 = 11, 4.0
    h = np.ones((steps, 1, 1))
    bound = pcrlb_recursion(
        np.array([[1e12]]), np.eye(1), np.zeros((1, 1)), h, np.array([[sigma2]]), np.full(steps, pd)
    )
    np.testing.assert_allclose(bound[-1, 0, 0], sigma2 / (pd * (steps - 1)), rtol=1e-6)
    full = pcrlb_recursion(
        np.array([[1e12]]), np.eye(1), np.zeros((1, 1)), h, np.array([[sigma2]]), np.ones(steps)
    )
    assert bound[-1, 0, 0] > full[-1, 0, 0]


def test_partial_detection_is_the_information_form():
    """The recursion against the information form written out from its definition,
    J_k = (Q + F J_{k-1}^{-1} F^T)^{-1} + pd_k H_k^T R^{-1} H_k, with 0 < pd < 1."""
    rng = np.random.default_rng(5)
    n, m, steps = 4, 2, 12
    f = np.eye(n) + 0.1 * rng.normal(size=(n, n))
    q = 0.05 * np.eye(n)
    r = np.diag([0.3, 1.5])
    p0 = np.diag([5.0, 1.0, 5.0, 1.0])
    h = rng.normal(size=(steps, m, n))
    pd = rng.uniform(0.1, 0.9, steps)
    bound = pcrlb_recursion(p0, f, q, h, r, pd)
    j = np.linalg.inv(p0)
    for k in range(1, steps):
        j = np.linalg.inv(q + f @ np.linalg.inv(j) @ f.T) + pd[k] * h[k].T @ np.linalg.inv(r) @ h[k]
        np.testing.assert_allclose(bound[k], np.linalg.inv(j), rtol=1e-8, atol=1e-12)


@pytest.mark.parametrize("sound_speed", [1000.0, 1480.0, 1540.0])
def test_jacobian_at_other_sound_speeds(sound_speed):
    """The frequency row follows c: finite differences of h at the same c."""
    state = np.array([6000.0, -4.0, 9000.0, 2.0, 250.0])
    cxy, cv = np.array([300.0, -200.0]), np.array([5.0, 1.0])
    jac = measurement_jacobian(state, cxy, cv, sound_speed)
    steps = np.array([1.0, 1e-3, 1.0, 1e-3, 1e-4])
    for i, step in enumerate(steps):
        up, down = state.copy(), state.copy()
        up[i] += step
        down[i] -= step
        d = measurement_function(up, cxy, cv, sound_speed) - measurement_function(
            down, cxy, cv, sound_speed
        )
        np.testing.assert_allclose(jac[:, i], d / (2 * step), rtol=1e-5, atol=1e-12)


def test_tma_bound_uses_its_sound_speed():
    """``tma_pcrlb(..., sound_speed=c)`` is the recursion on the Jacobians at that c, and a
    slower c (a larger Doppler slope f0 / c) gives a different bound than 1500 m/s."""
    cfg = TMAConfig()
    f, q = process_model(cfg, 60.0, 0.002)
    t = np.arange(8.0)[:, None]
    truth = np.hstack([8000.0 - 180 * t, -3 + 0 * t, 5000.0 + 60 * t, 1 + 0 * t, 300 + 0 * t])
    carrier = np.hstack([300 * t, 0 * t, 5 + 0 * t, 0 * t])
    p0 = np.diag([1e6, 25.0, 1e6, 25.0, 4.0])
    r = np.diag([1e-4, 0.0025])
    pd = np.full(8, 0.7)
    slow = tma_pcrlb(truth, carrier, p0, pd, f, q, r, sound_speed=1000.0)
    jac = measurement_jacobian(truth, carrier[:, :2], carrier[:, 2:], 1000.0)
    np.testing.assert_allclose(slow, pcrlb_recursion(p0, f, q, jac, r, pd), rtol=1e-12)
    nominal = tma_pcrlb(truth, carrier, p0, pd, f, q, r)
    assert not np.allclose(slow[-1], nominal[-1], rtol=1e-3)


def test_float32_inputs_are_computed_in_float64():
    """Inputs are converted to float64 first: float32 arrays give the float64 answer."""
    state = np.array([6000.1, -4.3, 9000.7, 2.9, 250.3])
    cxy, cv = np.array([300.2, -200.6]), np.array([5.1, 1.3])
    low = [a.astype(np.float32) for a in (state, cxy, cv)]
    exact = [a.astype(np.float64) for a in low]
    np.testing.assert_array_equal(measurement_jacobian(*low), measurement_jacobian(*exact))
    rng = np.random.default_rng(2)
    f = (np.eye(3) + 0.1 * rng.normal(size=(3, 3))).astype(np.float32)
    q = (0.01 * np.eye(3)).astype(np.float32)
    h = rng.normal(size=(4, 1, 3)).astype(np.float32)
    p0, r, pd = np.eye(3, dtype=np.float32), np.full((1, 1), 0.3, np.float32), np.ones(4)
    args = (p0, f, q, h, r, pd.astype(np.float32))
    np.testing.assert_array_equal(
        pcrlb_recursion(*args), pcrlb_recursion(*(a.astype(np.float64) for a in args))
    )


def test_jacobian_broadcasts_the_carrier_velocity():
    """One state, one carrier position, three carrier velocities: three Jacobians."""
    state = np.array([6000.0, -4.0, 9000.0, 2.0, 250.0])
    cv = np.array([[5.0, 0.0], [0.0, 5.0], [-3.0, 2.0]])
    jac = measurement_jacobian(state, np.zeros(2), cv)
    assert jac.shape == (3, 2, 5)
    for i in range(3):
        np.testing.assert_array_equal(jac[i], measurement_jacobian(state, np.zeros(2), cv[i]))


@pytest.mark.parametrize(
    "pd", [np.ones(4), np.full(6, 0.5), np.array([1.0, 0.5, -0.1, 1.0, 1.0])], ids=str
)
def test_pd_must_be_one_probability_per_step(pd):
    """pd has one entry per step (5 here), each in [0, 1]: a wrong length is an error even
    with valid entries, and so is a negative entry."""
    h = np.zeros((5, 1, 2))
    with pytest.raises(ValueError, match=r"^pd: expected 5 probabilities in \[0, 1\]"):
        pcrlb_recursion(np.eye(2), np.eye(2), np.zeros((2, 2)), h, np.eye(1), pd)
