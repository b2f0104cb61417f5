"""Covariance repair: what the filter bank does with a result that fails the acceptance test.

A covariance without sigma points (:func:`bot_env.tma.ukf_kernel.symmetrise_and_check`) gets
the eigenvalues of its correlation matrix clipped (:func:`repair_covariance`), else the last
good covariance inflated (:func:`fallback_covariance`), else a diagonal one from the prior's
spreads (:func:`default_covariance`).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from bot_env.tma.config import AUTO, TMAConfig
from bot_env.tma.priors import TargetLaw, velocity_prior
from bot_env.tma.ukf_kernel import has_sigma_points

#: floor of the eigenvalues of the correlation matrix in a repair (dimensionless)
REPAIR_EIGEN_FLOOR = 1e-8
#: factor applied to the last good covariance when a repair falls back to it
FALLBACK_INFLATION = 2.0

Array = np.ndarray


def repair_covariance(p: Array, floor: float = REPAIR_EIGEN_FLOOR) -> Array | None:
    """Nearest-looking positive definite covariance, or None when ``p`` is beyond repair.

    The symmetrised matrix as a correlation matrix (m^2, (m/s)^2 and Hz^2 entries alike), its
    eigenvalues clipped to ``floor`` times the largest, scaled back.

    Parameters
    ----------
    p, floor : np.ndarray (n, n), float
        The covariance and the relative eigenvalue floor (dimensionless).

    Returns
    -------
    np.ndarray, shape (n, n), or None
        None if ``p`` has non-finite entries or a non-positive variance.
    """
    p = 0.5 * (p + p.T)
    d = np.diag(p)
    if not (np.all(np.isfinite(p)) and np.all(d > 0.0)):
        return None
    s = np.sqrt(d)
    corr = p / np.outer(s, s)
    w, v = np.linalg.eigh(corr)
    w = np.maximum(w, floor * max(float(w[-1]), 1.0))
    out = np.outer(s, s) * ((v * w) @ v.T)
    return 0.5 * (out + out.T)


def default_covariance(
    config: TMAConfig, law: TargetLaw | None, prior_range_std: float, step: int
) -> Array:
    """Diagonal covariance (5, 5) from the prior's standard deviations (the last resort).

    The range spread is the config's number, else the track's own prior's
    (``prior_range_std`` > 0), else the law's widest position spread at ``step``; the velocity
    variances are the law's at ``step`` (``prior_velocity: auto``) or
    ``prior_speed_std_mps^2``; f0 has ``prior_f0_std_hz^2``.
    """
    if config.prior_range_std_m != AUTO:
        sr = float(config.prior_range_std_m)
    elif prior_range_std > 0.0:
        sr = prior_range_std
    else:  # a track started from an estimate that never had a prior: the law's spread
        assert law is not None  # check_law: "auto" needs a law
        sr = math.sqrt(float(np.linalg.eigvalsh(law.position_at(step)[1])[-1]))
    if config.auto_velocity:
        vx2, vy2 = np.diag(velocity_prior(config, law, step)[1]).tolist()
    else:
        vx2 = vy2 = config.prior_speed_std_mps**2
    return np.diag([sr**2, vx2, sr**2, vy2, config.prior_f0_std_hz**2])


def fallback_covariance(good_p: Array, lam: float, default: Callable[[], Array]) -> Array:
    """The last good covariance inflated by :data:`FALLBACK_INFLATION`, else ``default()``."""
    p: Array = FALLBACK_INFLATION * good_p
    if has_sigma_points(p, lam):
        return p
    return default()


def repaired_covariance(p: Array, good_p: Array, lam: float, default: Callable[[], Array]) -> Array:
    """A covariance with sigma points close to ``p``: repaired, else the fallback."""
    fixed = repair_covariance(p)
    if fixed is not None and has_sigma_points(fixed, lam):
        return fixed
    return fallback_covariance(good_p, lam, default)


__all__ = [
    "FALLBACK_INFLATION",
    "REPAIR_EIGEN_FLOOR",
    "default_covariance",
    "fallback_covariance",
    "repair_covariance",
    "repaired_covariance",
]
