"""The carrier's sonar as one sensor: detection and measurement, shared by env and filter."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import bot_env  # noqa: F401
from bot_env.acoustics.sonar import PassiveSonar
from bot_env.models.measurement import measurement_function, wrap_angle
from bot_env.models.sensor import PassiveSonarSensor
from bot_env.tma import TargetTracker
from bot_env.tma import measurement_function as tracker_measurement_function


def sensor(**kwargs):
    eq = PassiveSonar(noise_level=65.0, directivity_index=15.0, detection_threshold=10.0, **kwargs)
    return PassiveSonarSensor(eq, np.array([145.0, 140.0]), np.array([300.0, 250.0]), 1.0, 0.05)


def test_measure_is_the_noise_free_model_plus_scaled_noise():
    s = sensor()
    carrier_xy, carrier_v = np.array([[100.0, -50.0]]), np.array([[5.0, 0.0]])
    target = np.array([[[12_000.0, -4.0, 5_000.0, 1.0], [3_000.0, 2.0, -9_000.0, 0.5]]])
    noise = np.array([[[0.7, -1.3], [-0.2, 0.4]]])
    b, f = s.measure_rows(carrier_xy, carrier_v, target, noise)
    for k, f0 in enumerate((300.0, 250.0)):
        b0, fk = measurement_function(np.append(target[0, k], f0), carrier_xy[0], carrier_v[0])
        assert b[0, k] == float(wrap_angle(b0 + math.radians(1.0) * noise[0, k, 0]))
        assert f[0, k] == pytest.approx(fk + 0.05 * noise[0, k, 1])


def test_the_sensor_draws_h_of_the_truth_plus_noise():
    """The sensor's measurement is the measurement model's h(x) of the true state (with the
    tonal's rest frequency) plus its noise, the bearing wrapped: one h for sensor and filter."""
    rng = np.random.default_rng(0)
    s = sensor()
    targets = rng.normal([0, 0, 0, 0], [2e4, 5, 2e4, 5], (50, 2, 4))
    cxy, cv, noise = (
        rng.normal(0, 1e3, (50, 2)),
        rng.normal(0, 5, (50, 2)),
        rng.standard_normal((50, 2, 2)),
    )
    b, f = s.measure_rows(cxy, cv, targets, noise)
    for i in range(50):
        for k in range(2):
            state = np.append(targets[i, k], s.tonal_frequencies[k])
            h = measurement_function(state, cxy[i], cv[i], 1500.0)
            expected = (h[0] + s.bearing_std * noise[i, k, 0] + math.pi) % (2 * math.pi) - math.pi
            assert (b[i, k], f[i, k]) == (expected, h[1] + s.frequency_std * noise[i, k, 1])


def test_detection_by_the_sonar_equation_and_its_spread():
    s = sensor()
    se = s.signal_excess(np.array([84.0, 80.0]))  # FOM 85 dB and 80 dB
    np.testing.assert_allclose(se, [1.0, 0.0])
    np.testing.assert_array_equal(s.detect(se, np.zeros(2)), [True, False])
    fuzzy = sensor(se_sigma_db=3.0)
    assert fuzzy.detect(np.array([1.0, 1.0]), np.array([0.1, 0.99])).tolist() == [True, False]
    # many episodes at once: (n, K)
    se = s.signal_excess(np.array([[84.0, 90.0], [70.0, 60.0]]))
    assert s.detect(se, np.zeros((2, 2))).tolist() == [[True, False], [True, True]]


def test_one_measurement_model_for_env_and_filter():
    # the filter's h(x) is the measurement model's function, not a copy
    assert tracker_measurement_function is measurement_function
    env = gym.make("bot_env/Scenario3-v0").unwrapped
    assert isinstance(env.sensor, PassiveSonarSensor)
    assert TargetTracker.__module__ == "bot_env.tma.tracker"
