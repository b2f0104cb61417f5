"""The carrier's sonar as one sensor: detection and measurement, shared by env and filter."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np

import bot_env  # noqa: F401
from bot_env.acoustics.sonar import PassiveSonar
from bot_env.models.geometry import wrap_angle
from bot_env.models.measurement import measurement_function
from bot_env.models.sensor import PassiveSonarSensor
from bot_env.tma import TargetTracker
from bot_env.tma import measurement_function as tracker_measurement_function


def sensor(**kwargs):
    eq = PassiveSonar(noise_level=65.0, directivity_index=15.0, detection_threshold=10.0, **kwargs)
    return PassiveSonarSensor(eq, np.array([145.0, 140.0]), np.array([300.0, 250.0]), 1.0, 0.05)


def test_measure_is_the_noise_free_model_plus_scaled_noise():
    s = sensor()
    carrier_xy, carrier_v = np.array([100.0, -50.0]), np.array([5.0, 0.0])
    target = np.array([12_000.0, -4.0, 5_000.0, 1.0])
    noise = np.array([0.7, -1.3])
    z = s.measure(carrier_xy, carrier_v, target, 1, 70.0, noise)  # SE = 140 - 70 - 60 > 0
    b0, f0 = measurement_function(np.append(target, 250.0), carrier_xy, carrier_v)
    assert z.bearing == float(wrap_angle(b0 + math.radians(1.0) * 0.7))
    assert np.isclose(z.frequency, f0 - 1.3 * 0.05)


def test_measure_returns_none_when_not_detected():
    s = sensor()
    args = (np.zeros(2), np.zeros(2), np.array([1e4, 0.0, 0.0, 0.0]), 0)
    assert s.measure(*args, 90.0, np.zeros(2)) is None  # SE = 145 - 90 - 60 < 0
    assert s.measure(*args, 80.0, np.zeros(2)) is not None
    fuzzy = sensor(se_sigma_db=3.0)
    assert fuzzy.measure(*args, 84.0, np.zeros(2), draw=0.99) is None  # Pd(1 dB) < 0.99
    assert fuzzy.measure(*args, 84.0, np.zeros(2), draw=0.1) is not None


def test_the_sensor_draws_h_of_the_truth_plus_noise():
    """The sensor's measurement is the measurement model's h(x) of the true state (with the
    tonal's rest frequency) plus its noise, the bearing wrapped: one h for sensor and filter."""
    rng = np.random.default_rng(0)
    s = sensor()
    for _ in range(50):
        target = rng.normal([0, 0, 0, 0], [2e4, 5, 2e4, 5])
        cxy, cv, noise = rng.normal(0, 1e3, 2), rng.normal(0, 5, 2), rng.standard_normal(2)
        z = s.measure(cxy, cv, target, 0, 0.0, noise)
        assert z is not None
        h = measurement_function(np.append(target, s.tonal_frequencies[0]), cxy, cv, 1500.0)
        b = (h[0] + s.bearing_std * noise[0] + math.pi) % (2 * math.pi) - math.pi
        assert (z.bearing, z.frequency) == (b, h[1] + s.frequency_std * noise[1])


def test_detection_by_the_sonar_equation_and_its_spread():
    s = sensor()
    se = s.signal_excess(np.array([84.0, 80.0]))  # FOM 85 dB and 80 dB
    np.testing.assert_allclose(se, [1.0, 0.0])
    np.testing.assert_array_equal(s.detect(se, np.zeros(2)), [True, False])
    fuzzy = sensor(se_sigma_db=3.0)
    assert fuzzy.detect(np.array([1.0, 1.0]), np.array([0.1, 0.99])).tolist() == [True, False]
    se, detected, z = s.observe(
        np.zeros(2),
        np.zeros(2),
        np.array([[1e4, 0, 0, 0], [0, 0, 1e4, 0]]),
        np.array([84, 90]),
        np.zeros((2, 2)),
        np.zeros(2),
    )
    assert detected.tolist() == [True, False] and z[1] is None and z[0] is not None


def test_one_measurement_model_for_env_and_filter():
    # the filter's h(x) is the measurement model's function, not a copy
    assert tracker_measurement_function is measurement_function
    env = gym.make("bot_env/Scenario3-v0").unwrapped
    assert isinstance(env.sensor, PassiveSonarSensor)
    assert TargetTracker.__module__ == "bot_env.tma.tracker"
