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
