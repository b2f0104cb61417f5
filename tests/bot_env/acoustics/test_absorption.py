"""Thorp's absorption against values worked by hand from the cited per-km formula."""

import numpy as np
import pytest

from bot_env.ocean.ocean import absorption_db_per_m, thorp_db_per_km

# Jensen et al. (2011), eq. 1.47, f in kHz, dB/km; each sum done by hand, term by term:
# 1 kHz:  0.0033 + 0.11 * 1/2     + 44 * 1/4101   + 3e-4 * 1
#       = 0.0033 + 0.055          + 0.0107290905  + 0.0003
# 10 kHz: 0.0033 + 0.11 * 100/101 + 44 * 100/4200 + 3e-4 * 100
#       = 0.0033 + 0.1089108911   + 1.0476190476  + 0.03
# 0 Hz:   the constant term alone (the per-kyd 0.003 was here before field algorithm 2)
HAND = {1000.0: 0.0693290905, 10_000.0: 1.1898299387, 0.0: 0.0033}


@pytest.mark.parametrize("frequency, expected", sorted(HAND.items()))
def test_thorp_per_km_matches_hand_values(frequency, expected):
    assert float(thorp_db_per_km(frequency)) == pytest.approx(expected, abs=1e-9)


def test_absorption_db_per_m_models():
    assert absorption_db_per_m("thorp", 1000.0) == pytest.approx(HAND[1000.0] / 1000.0)
    assert absorption_db_per_m("none", 1000.0) == 0.0
    with pytest.raises(ValueError, match="volume_absorption: got 'x'"):
        absorption_db_per_m("x", 1000.0)
    np.testing.assert_allclose(
        thorp_db_per_km(np.array([1000.0, 10_000.0])), [HAND[1000.0], HAND[10_000.0]], atol=1e-9
    )
