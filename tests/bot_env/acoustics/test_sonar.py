"""The passive sonar equation and detection probability."""

import re

import numpy as np
import pytest
from scipy.stats import norm

from bot_env.acoustics.sonar import PassiveSonar
from bot_env.validation import ConfigError


def test_signal_excess_is_the_passive_sonar_equation():
    s = PassiveSonar(noise_level=70.0, directivity_index=15.0, detection_threshold=10.0)
    # SE = SL - TL - (NL - DI) - DT = 150 - 80 - 55 - 10
    assert float(s.signal_excess(150.0, 80.0)) == pytest.approx(5.0)
    se = s.signal_excess(150.0, np.array([80.0, 85.0, 90.0]))
    np.testing.assert_array_equal(s.detection_probability(se), [1.0, 0.0, 0.0])


def test_detection_probability():
    s = PassiveSonar(70.0, 15.0, 10.0, se_sigma_db=5.0)
    assert float(s.detection_probability(0.0)) == pytest.approx(0.5)
    assert float(s.detection_probability(5.0)) == pytest.approx(norm.cdf(1.0))
    hard = PassiveSonar(70.0, 15.0, 10.0)
    np.testing.assert_array_equal(hard.detection_probability([-1.0, 1.0]), [0.0, 1.0])


def test_from_dict_validates():
    with pytest.raises(ConfigError, match=r"sonar.directivity_index.*-3"):
        PassiveSonar.from_dict(
            {"noise_level": 70, "directivity_index": -3, "detection_threshold": 10}
        )
    with pytest.raises(ConfigError, match="unknown key"):
        PassiveSonar.from_dict(
            {"noise_level": 70, "directivity_index": 3, "detection_threshold": 10, "gain": 1}
        )


BASE = {"noise_level": 70, "directivity_index": 15, "detection_threshold": 10}


def test_from_dict_keeps_every_term_and_the_spread():
    """Each YAML key reaches its term: a stochastic detector (``se_sigma_db``) stays one."""
    s = PassiveSonar.from_dict({**BASE, "se_sigma_db": 4.0})
    assert (s.noise_level, s.directivity_index, s.detection_threshold, s.se_sigma_db) == (
        70.0,
        15.0,
        10.0,
        4.0,
    )
    # Pd = Phi(SE / 4 dB) for SE = 150 - 80 - (70 - 15) - 10 = 5 dB: a fraction, not 0 or 1
    pd = float(s.detection_probability(s.signal_excess(150.0, 80.0)))
    assert pd == pytest.approx(norm.cdf(5.0 / 4.0))
    # without the key the detector is deterministic
    assert PassiveSonar.from_dict(BASE).se_sigma_db == 0.0


@pytest.mark.parametrize(
    "key, low, high, unit",
    [
        ("noise_level", 0, 160, "dB re 1 uPa^2"),
        ("directivity_index", 0, 40, "dB"),
        ("detection_threshold", -40, 60, "dB"),
        ("se_sigma_db", 0, 30, "dB"),
    ],
)
def test_from_dict_range_of_each_term(key, low, high, unit):
    """The bounds are inclusive: each end is accepted, a step past it is an error naming the
    field, the value, the range and the unit."""
    for ok in (low, high):
        assert getattr(PassiveSonar.from_dict({**BASE, key: ok}), key) == ok
    for bad in (low - 0.01, high + 0.01):
        message = (
            f"sonar.{key}: got {bad!r}; allowed: a finite number >= {low} and <= {high} ({unit})"
        )
        with pytest.raises(ConfigError, match=f"^{re.escape(message)}$"):
            PassiveSonar.from_dict({**BASE, key: bad})
    with pytest.raises(ConfigError, match=rf"^carrier_sonar\.{key}: got"):
        PassiveSonar.from_dict({**BASE, key: high + 1}, field="carrier_sonar")


def test_detection_probability_boundary_and_spread():
    """``SE > 0`` is strict for the deterministic detector; Phi(SE / sigma) otherwise."""
    hard = PassiveSonar(70.0, 15.0, 10.0)
    np.testing.assert_array_equal(hard.detection_probability([-1e-9, 0.0, 1e-9]), [0, 0, 1])
    soft = PassiveSonar(70.0, 15.0, 10.0, se_sigma_db=2.0)
    np.testing.assert_allclose(
        soft.detection_probability([-2.0, 0.0, 3.0]), norm.cdf([-1.0, 0.0, 1.5]), rtol=1e-12
    )


def test_from_dict_key_errors_name_the_mapping():
    with pytest.raises(ConfigError, match=r"^sonar: unknown key"):
        PassiveSonar.from_dict({**BASE, "gain": 1})
    with pytest.raises(ConfigError, match=r"^carrier_sonar: missing required key"):
        PassiveSonar.from_dict({"noise_level": 70}, field="carrier_sonar")
