"""The tracker's own guards (issue 13): a TMAConfig built by hand, outside any scenario, still
fails with a one-line ConfigError naming the settings, never inside filterpy or numpy."""

import math

import numpy as np
import pytest

from bot_env.tma import TargetTracker, TMAConfig
from bot_env.tma.model import MIN_SIGMA_SPREAD, check_sigma_spread
from bot_env.tma.priors import initial_state
from bot_env.validation import ConfigError


@pytest.mark.parametrize("kernel", ["filterpy", "numba"])
@pytest.mark.parametrize(("alpha", "kappa"), [(1e-200, 0.0), (0.3, -5 + 1e-12)])
def test_sigma_points_that_divide_by_zero_are_refused(kernel, alpha, kappa):
    """Was: ZeroDivisionError inside filterpy's MerweScaledSigmaPoints."""
    config = TMAConfig(alpha=alpha, kappa=kappa, kernel=kernel)
    with pytest.raises(ConfigError, match=r"^tma\.alpha, tma\.kappa: got alpha .*; allowed: "):
        TargetTracker(config, 60.0, 0.001)


def test_the_textbook_alpha_passes():
    check_sigma_spread(TMAConfig(alpha=1e-3))
    assert 1e-3**2 * 5 >= MIN_SIGMA_SPREAD
    TargetTracker(TMAConfig(alpha=1e-3), 60.0, 0.001)


@pytest.mark.parametrize(
    "settings",
    [
        {"prior_range_m": 1e200, "prior_range_std_m": 1.0},
        {"prior_range_m": 1e4, "prior_range_std_m": 1e200},
        {"prior_speed_std_mps": 1e200},
        {"prior_f0_std_hz": 1e200},
    ],
)
def test_a_prior_that_overflows_is_refused(settings):
    """Was: OverflowError (34, 'Numerical result out of range') at the first detection."""
    tracker = TargetTracker(TMAConfig(**settings), 60.0, 0.001)
    with pytest.raises(ConfigError, match=r"^tma: the prior .* overflows; allowed: "):
        tracker.initialize(np.zeros(2), 0.3, 300.0)
    assert not tracker.initialized


def test_a_finite_prior_is_unchanged():
    x, p = initial_state(TMAConfig(), np.zeros(2), 0.3, 300.0)
    assert np.all(np.isfinite(x)) and np.all(np.isfinite(p))
    assert x[4] == 300.0 and p[1, 1] == 25.0 and math.isclose(p[4, 4], 4.0)
