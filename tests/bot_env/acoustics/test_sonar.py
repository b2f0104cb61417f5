"""The passive sonar equation and detection probability."""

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
