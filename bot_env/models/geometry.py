"""Bearings, ranges and Doppler shifts: the one place where angles are defined and wrapped.

Frame: x east, y north, z down (m). A *bearing* is measured clockwise from north (the y axis),
``atan2(dx, dy)``, in radians, wrapped to [-pi, pi).
"""

from __future__ import annotations

import numpy as np

NOMINAL_SOUND_SPEED = 1500.0  # m/s, for Doppler shifts


def wrap_angle(angle: np.ndarray | float) -> np.ndarray:
    """Wrap angles (rad) to [-pi, pi)."""
    return (np.asarray(angle, dtype=float) + np.pi) % (2.0 * np.pi) - np.pi


def bearing(observer_xy: np.ndarray, target_xy: np.ndarray) -> np.ndarray:
    """Bearing (rad, clockwise from north, in [-pi, pi)) from observer to target.

    Parameters
    ----------
    observer_xy, target_xy : array_like, shape (..., 2)
        Horizontal positions (x east, y north) in m.
    """
    d = np.asarray(target_xy, dtype=float) - np.asarray(observer_xy, dtype=float)
    return wrap_angle(np.arctan2(d[..., 0], d[..., 1]))


def range_rate(
    observer_xy: np.ndarray,
    observer_vxy: np.ndarray,
    target_xy: np.ndarray,
    target_vxy: np.ndarray,
) -> np.ndarray:
    """d(range)/dt (m/s): positive when the platforms open, negative when they close."""
    d = np.asarray(target_xy, dtype=float) - np.asarray(observer_xy, dtype=float)
    v = np.asarray(target_vxy, dtype=float) - np.asarray(observer_vxy, dtype=float)
    r = np.maximum(np.hypot(d[..., 0], d[..., 1]), 1e-9)
    return (d[..., 0] * v[..., 0] + d[..., 1] * v[..., 1]) / r


def doppler_frequency(
    rest_frequency: np.ndarray | float,
    range_rate_mps: np.ndarray | float,
    sound_speed: float = NOMINAL_SOUND_SPEED,
) -> np.ndarray:
    """Received frequency (Hz) of a tonal: ``f0 (1 - rdot / c)`` (first order in rdot / c).

    Closing platforms (``rdot < 0``) hear a higher frequency.
    """
    return np.asarray(rest_frequency, dtype=float) * (
        1.0 - np.asarray(range_rate_mps, dtype=float) / sound_speed
    )
