"""The TMA filter's model: state, motion and measurement noise, sigma points, divergence test.

State ``(x, vx, y, vy, f0)``: target position (m, x east, y north), velocity (m/s) and the rest
frequency of its tonal (Hz); NCV kinematics with a slow random walk of ``f0``; measurements of
:mod:`bot_env.models.measurement` with noise ``R``; filterpy's Merwe scaled sigma points.
"""

from __future__ import annotations

import math

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints
from scipy.linalg import block_diag

from bot_env.models.targets import NCVTargetModel
from bot_env.tma.config import TMAConfig
from bot_env.validation import ConfigError

#: dimension of the filter's state (x, vx, y, vy, f0)
STATE_DIM = 5
#: dimension of a measurement (bearing, frequency)
MEAS_DIM = 2

Array = np.ndarray


def filter_process_noise(config: TMAConfig, sigma_eps: float | None) -> float:
    """The filter's process noise (m/s^2): ``config.sigma_eps``, else ``sigma_eps``, or raise."""
    sigma = config.sigma_eps if config.sigma_eps is not None else sigma_eps
    if sigma is None:
        raise ConfigError(
            "tma.sigma_eps: not set and no target model given; allowed: a process noise "
            "(m/s^2) in the tma block, or a tracker built with the target's model"
        )
    return float(sigma)


def process_model(
    config: TMAConfig, dt: float, sigma_eps: float | None = None
) -> tuple[Array, Array]:
    """Transition F (5, 5) and process covariance Q (5, 5) for one step of ``dt`` s.

    ``F = blockdiag(F_ncv, 1)`` and ``Q = blockdiag(sigma_eps^2 K K^T, f0_drift_std^2)`` with
    ``F_ncv`` and ``K`` of :class:`~bot_env.models.targets.NCVTargetModel` and ``sigma_eps``
    (m/s^2) of :func:`filter_process_noise`.
    """
    model = NCVTargetModel(dt=dt, sigma_eps=filter_process_noise(config, sigma_eps))
    transition = block_diag(model.transition, np.eye(1))
    q = block_diag(model.process_covariance, np.array([[config.f0_drift_std_hz**2]]))
    return transition, q


def measurement_covariance(config: TMAConfig) -> Array:
    """R (2, 2): ``diag(bearing_std^2 (rad^2), frequency_std^2 (Hz^2))``."""
    return np.diag([math.radians(config.bearing_std_deg) ** 2, config.frequency_std_hz**2])


def nis_threshold(config: TMAConfig) -> float:
    """The divergence test's threshold on a window sum of NIS (inf with ``nis_window: 0``).

    ``chi2.ppf(1 - nis_false_alarm, 2 nis_window)``: each NIS of a consistent filter is
    chi-square with 2 degrees of freedom (bearing and frequency).
    """
    if config.nis_window == 0:
        return math.inf
    from scipy.stats import chi2

    return float(chi2.isf(config.nis_false_alarm, 2 * config.nis_window))


def sigma_lambda(config: TMAConfig, n: int = STATE_DIM) -> float:
    """``lambda = alpha^2 (n + kappa) - n`` of the Merwe scaled sigma points."""
    return config.alpha**2 * (n + config.kappa) - n


#: smallest ``n + lambda = alpha^2 (n + kappa)`` a tracker accepts: the sigma-point weights
#: are ``1 / (2 (n + lambda))`` (filterpy divides by it; 5e-6 at alpha = 1e-3, kappa = 0)
MIN_SIGMA_SPREAD = 1e-6


def check_sigma_spread(config: TMAConfig, n: int = STATE_DIM) -> None:
    """Division guard: ConfigError when ``alpha^2 (n + kappa)`` (filterpy divides by it) < floor."""
    spread = config.alpha**2 * (n + config.kappa)
    if not spread >= MIN_SIGMA_SPREAD:
        raise ConfigError(
            f"tma.alpha, tma.kappa: got alpha {config.alpha:g}, kappa {config.kappa:g} "
            f"(alpha^2 ({n} + kappa) = {spread:.3g}); allowed: alpha^2 ({n} + kappa) >= "
            f"{MIN_SIGMA_SPREAD:g} (the UKF's sigma-point weights divide by it)"
        )


def sigma_weights(config: TMAConfig) -> tuple[Array, Array]:
    """Mean and covariance weights ``Wm``, ``Wc`` (shape (11,)) of the scaled sigma points.

    filterpy's own (``MerweScaledSigmaPoints``): ``Wm = Wc = 1 / (2 (n + lambda))`` except
    ``Wm[0] = lambda / (n + lambda)`` and ``Wc[0] = Wm[0] + 1 - alpha^2 + beta``.
    """
    points = MerweScaledSigmaPoints(
        STATE_DIM, alpha=config.alpha, beta=config.beta, kappa=config.kappa
    )
    return (
        np.ascontiguousarray(points.Wm, dtype=float),
        np.ascontiguousarray(points.Wc, dtype=float),
    )


__all__ = [
    "MEAS_DIM",
    "MIN_SIGMA_SPREAD",
    "STATE_DIM",
    "check_sigma_spread",
    "filter_process_noise",
    "measurement_covariance",
    "nis_threshold",
    "process_model",
    "sigma_lambda",
    "sigma_weights",
]
