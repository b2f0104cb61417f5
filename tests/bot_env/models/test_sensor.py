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


@pytest.mark.parametrize("sound_speed", [1450.0, 1530.0])
def test_the_sensor_doppler_uses_its_sound_speed(sound_speed):
    """The sensor's frequencies are h(x) at its own c (not the nominal 1500 m/s)."""
    eq = PassiveSonar(noise_level=65.0, directivity_index=15.0, detection_threshold=10.0)
    s = PassiveSonarSensor(eq, np.array([145.0]), np.array([300.0]), 1.0, 0.05, True, sound_speed)
    cxy, cv = np.array([[0.0, 0.0]]), np.array([[0.0, 6.0]])
    target = np.array([[[0.0, 0.0, 10_000.0, -4.0]]])  # due north, closing at 10 m/s
    _, f = s.measure_rows(cxy, cv, target, np.zeros((1, 1, 2)))
    assert f[0, 0] == pytest.approx(300.0 * (1 + 10.0 / sound_speed), rel=1e-12)
    state = np.append(target[0, 0], 300.0)
    assert f[0, 0] == pytest.approx(measurement_function(state, cxy[0], cv[0], sound_speed)[1])


def test_detection_threshold_to_a_fraction_of_a_db():
    """SE = SL - TL - (NL - DI) - DT written out: detected half a dB above the threshold,
    missed half a dB below, for each target's own source level."""
    s = sensor()  # NL 65, DI 15, DT 10; SL 145 and 140 dB
    tl_at_threshold = np.array([145.0, 140.0]) - (65.0 - 15.0) - 10.0  # SE = 0
    for shift, detected in ((-0.5, True), (0.5, False)):
        se = s.signal_excess(tl_at_threshold + shift)
        np.testing.assert_allclose(se, [-shift, -shift], atol=1e-12)
        assert s.detect(se, np.zeros(2)).tolist() == [detected, detected]
    # the spread: Pd = Phi(SE / sigma) against the uniform draw
    fuzzy = sensor(se_sigma_db=2.0)
    se = fuzzy.signal_excess(tl_at_threshold - 1.0)  # SE = +1 dB: Pd = Phi(0.5) = 0.691
    assert fuzzy.detect(se, np.array([0.68, 0.70])).tolist() == [True, False]
    # not required: every target is measured whatever its SE
    free = PassiveSonarSensor(
        PassiveSonar(65.0, 15.0, 10.0), np.array([100.0]), np.array([300.0]), 1.0, 0.05, False
    )
    assert free.detect(np.array([[-30.0]]), np.ones((1, 1))).tolist() == [[True]]
    assert free.n_targets == 1 and s.n_targets == 2


def test_detect_returns_a_boolean_mask():
    """Detections index the measurements: a bool array in every branch."""
    for s in (sensor(), sensor(se_sigma_db=2.0)):
        assert s.detect(np.array([[1.0, -1.0]]), np.full((1, 2), 0.5)).dtype == bool
    free = PassiveSonarSensor(
        PassiveSonar(65.0, 15.0, 10.0), np.array([100.0]), np.array([300.0]), 1.0, 0.05, False
    )
    assert free.detect(np.array([[-30.0]]), np.ones((1, 1))).dtype == bool


def test_a_one_db_spread_is_still_stochastic():
    """se_sigma_db = 1 dB: Pd = Phi(SE / 1 dB) against the draw, not the SE > 0 rule."""
    s = sensor(se_sigma_db=1.0)
    se = np.array([0.5, -0.5])  # Pd = 0.691 and 0.309
    assert s.detect(se, np.array([0.8, 0.2])).tolist() == [False, True]
    assert s.detect(se, np.array([0.6, 0.4])).tolist() == [True, False]


def test_zero_detection_probability_is_never_a_detection():
    """u < Pd with u in [0, 1): a target whose Pd is 0 is missed even by the draw 0.0."""
    s = sensor(se_sigma_db=2.0)
    assert s.equation.detection_probability(-100.0) == 0.0
    assert s.detect(np.array([-100.0, 3.0]), np.zeros(2)).tolist() == [False, True]


def test_measure_rows_with_other_tonals():
    """Given tonal frequencies replace the sensor's own (the filter's particles' f0)."""
    s = sensor()
    cxy, cv = np.array([[0.0, 0.0]]), np.array([[0.0, 5.0]])
    target = np.array([[[0.0, 0.0, 8_000.0, 0.0], [8_000.0, 0.0, 0.0, 0.0]]])
    noise = np.zeros((1, 2, 2))
    _, own = s.measure_rows(cxy, cv, target, noise)
    _, other = s.measure_rows(cxy, cv, target, noise, np.array([200.0, 400.0]))
    for k, f0 in enumerate((200.0, 400.0)):
        state = np.append(target[0, k], f0)
        assert other[0, k] == pytest.approx(measurement_function(state, cxy[0], cv[0])[1])
    assert own[0, 0] == pytest.approx(300.0 * (1 + 5.0 / 1500.0))
