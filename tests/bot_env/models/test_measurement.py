"""The measurement model h(x) against the geometry written out in the test."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bot_env.models.measurement import bearing_frequency, measurement_function, wrap_angle


def _written_out(s, cx, cy, cvx, cvy, c):
    """Bearing clockwise from north and the Doppler-shifted tonal, by hand."""
    dx, dy = s[0] - cx, s[2] - cy
    b = math.atan2(dx, dy)  # clockwise from north: x east, y north
    while b >= math.pi:
        b -= 2 * math.pi
    while b < -math.pi:
        b += 2 * math.pi
    r = math.sqrt(dx * dx + dy * dy)
    rdot = (dx * (s[1] - cvx) + dy * (s[3] - cvy)) / r  # d|d|/dt
    return b, s[4] * (1.0 - rdot / c)


def test_h_is_the_bearing_and_doppler_of_the_geometry():
    rng = np.random.default_rng(1)
    out = np.empty(2)
    for _ in range(500):
        s = rng.normal([0, 0, 0, 0, 300], [2e4, 8, 2e4, 8, 50])
        cx, cy, cvx, cvy = rng.normal(0, [5e3, 5e3, 6, 6])
        bearing_frequency(s, np.array([cx, cy, cvx, cvy]), 1500.0, out)
        b, f = _written_out(s, cx, cy, cvx, cvy, 1500.0)
        assert math.isclose(out[0], b, rel_tol=0, abs_tol=1e-12)
        assert math.isclose(out[1], f, rel_tol=1e-12)


def test_cardinal_bearings_and_the_sign_of_doppler():
    carrier_xy, still = np.zeros(2), np.zeros(2)
    north, east, south = (
        np.array([0.0, 0, 1e4, 0, 300]),
        np.array([1e4, 0, 0, 0, 300]),
        np.array([0.0, 0, -1e4, 0, 300]),
    )
    assert measurement_function(north, carrier_xy, still)[0] == 0.0
    assert measurement_function(east, carrier_xy, still)[0] == pytest.approx(math.pi / 2)
    assert measurement_function(south, carrier_xy, still)[0] == pytest.approx(-math.pi)  # [-pi, pi)
    closing = measurement_function(north, carrier_xy, np.array([0.0, 5.0]))[1]
    opening = measurement_function(north, carrier_xy, np.array([0.0, -5.0]))[1]
    assert closing == pytest.approx(300 * (1 + 5 / 1500)) and opening < 300 < closing


def test_measurement_function_broadcasts_states_and_carriers():
    rng = np.random.default_rng(2)
    states = rng.normal([0, 0, 0, 0, 300], [1e4, 5, 1e4, 5, 1], (4, 3, 5))
    cxy, cv = rng.normal(0, 1e3, (3, 2)), rng.normal(0, 5, (3, 2))
    got = measurement_function(states, cxy, cv)
    assert got.shape == (4, 3, 2)
    for i in range(4):
        for j in range(3):
            np.testing.assert_array_equal(
                got[i, j], measurement_function(states[i, j], cxy[j], cv[j])
            )


def test_wrap_angle_maps_to_minus_pi_pi():
    for a in (-7.0, -math.pi, 0.0, math.pi, 3 * math.pi, 10.0):
        w = wrap_angle(a)
        assert -math.pi <= w < math.pi and math.isclose(math.cos(w), math.cos(a), abs_tol=1e-12)


def test_wrap_angle_keeps_any_shape():
    angles = np.array([[-7.0, 0.0, 4.0], [10.0, -math.pi, math.pi]])
    w = wrap_angle(angles)
    assert w.shape == (2, 3)
    for a, got in zip(angles.ravel(), w.ravel(), strict=True):
        expected = (a + math.pi) % (2 * math.pi) - math.pi
        assert got == expected


def test_one_state_seen_from_many_carriers():
    """A single state (5,) against carriers (3, 2): one measurement per carrier, the carriers'
    leading shape kept."""
    state = np.array([0.0, 0.0, 10_000.0, 0.0, 300.0])
    cxy = np.array([[0.0, 0.0], [10_000.0, 10_000.0], [0.0, 20_000.0]])
    cv = np.zeros((3, 2))
    got = measurement_function(state, cxy, cv)
    assert got.shape == (3, 2)
    np.testing.assert_allclose(got[:, 0], [0.0, -math.pi / 2, -math.pi], atol=1e-12)
    np.testing.assert_allclose(got[:, 1], 300.0)


def test_float32_inputs_are_measured_in_float64():
    """States and carriers are converted to float64 before h: float32 arrays give the
    float64 answer of the same values."""
    rng = np.random.default_rng(4)
    states = rng.normal([0, 0, 0, 0, 300], [1e4, 5, 1e4, 5, 1], (6, 5)).astype(np.float32)
    cxy, cv = rng.normal(0, 1e3, (6, 2)).astype(np.float32), rng.normal(0, 5, (6, 2))
    cv = cv.astype(np.float32)
    got = measurement_function(states, cxy, cv)
    ref = measurement_function(states.astype(float), cxy.astype(float), cv.astype(float))
    np.testing.assert_array_equal(got, ref)
