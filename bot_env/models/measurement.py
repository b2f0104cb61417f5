"""The passive sonar's measurement model ``h(x)``: bearing and Doppler-shifted frequency.

Written once, as a numba function of one state, and used by the sensor that draws the
carrier's measurements (:mod:`bot_env.models.sensor`) and by the onboard UKF (its numba kernel
:mod:`bot_env.tma.ukf_kernel`; through :func:`measurement_function`, filterpy's reference
filter and the re-initialisation fit). For a target at ``(x, y)`` moving at ``(vx, vy)`` with
tonal rest frequency ``f0``, seen by a carrier at ``(cx, cy)`` moving at ``(cvx, cvy)`` (m,
m/s, Hz; x east, y north)::

    bearing   = wrap(atan2(x - cx, y - cy))                  (rad, clockwise from north)
    frequency = f0 (1 - rdot / c),  rdot = (d . dv) / max(|d|, 1e-9 m)

with ``d = (x - cx, y - cy)``, ``dv = (vx - cvx, vy - cvy)``, ``c`` the sound speed (m/s) and
``wrap`` the one wrap rule, to [-pi, pi) (:func:`wrap`); closing platforms hear a higher
frequency. ``tests/bot_env/models/test_measurement.py`` checks it against the geometry.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: sound speed (m/s) of the Doppler model
NOMINAL_SOUND_SPEED = 1500.0
#: the smallest range (m) the range rate divides by (two platforms at one point)
MIN_RANGE_M = 1e-9


@njit(cache=True)
def wrap(angle: float) -> float:
    """An angle (rad) wrapped to [-pi, pi): ``(angle + pi) mod 2 pi - pi``."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True)
def _wrap_all(angles: np.ndarray) -> np.ndarray:
    out = np.empty(angles.shape[0])
    for i in range(angles.shape[0]):
        out[i] = wrap(angles[i])
    return out


def wrap_angle(angle: np.ndarray | float) -> np.ndarray:
    """Angles (rad, any shape) wrapped to [-pi, pi) by :func:`wrap`."""
    a = np.asarray(angle, dtype=float)
    return _wrap_all(np.ascontiguousarray(a).reshape(-1)).reshape(a.shape)


@njit(cache=True)
def bearing_frequency(s: np.ndarray, carrier: np.ndarray, sound_speed: float, out: np.ndarray):
    """``h(x)``: bearing (rad) and received frequency (Hz) of one state seen from the carrier.

    Parameters
    ----------
    s : np.ndarray, shape (5,)
        Target state (x, vx, y, vy, f0) in m, m/s, Hz.
    carrier : np.ndarray, shape (4,)
        Carrier position and velocity (x, y, vx, vy) in m and m/s.
    sound_speed : float
        c (m/s).
    out : np.ndarray, shape (2,)
        Output: bearing (rad) and frequency (Hz).
    """
    dx = s[0] - carrier[0]
    dy = s[2] - carrier[1]
    dvx = s[1] - carrier[2]
    dvy = s[3] - carrier[3]
    out[0] = wrap(math.atan2(dx, dy))
    r = max(np.hypot(dx, dy), MIN_RANGE_M)
    rdot = (dx * dvx + dy * dvy) / r
    out[1] = s[4] * (1.0 - rdot / sound_speed)


@njit(cache=True)
def measure_rows(states: np.ndarray, carriers: np.ndarray, sound_speed: float) -> np.ndarray:
    """:func:`bearing_frequency` of each row: states (m, 5), carriers (m, 4) -> (m, 2)."""
    out = np.empty((states.shape[0], 2))
    for i in range(states.shape[0]):
        bearing_frequency(states[i], carriers[i], sound_speed, out[i])
    return out


def measurement_function(
    state: np.ndarray,
    carrier_xy: np.ndarray,
    carrier_vxy: np.ndarray,
    sound_speed: float = NOMINAL_SOUND_SPEED,
) -> np.ndarray:
    """Noise-free bearing and received frequency of target states seen from the carrier.

    Parameters
    ----------
    state : array_like, shape (..., 5)
        Target states (x, vx, y, vy, f0) in m, m/s and Hz.
    carrier_xy, carrier_vxy : array_like, shape (..., 2)
        Carrier position (m) and velocity (m/s) at the measurement time, broadcast against
        ``state``.
    sound_speed : float
        c (m/s) of the Doppler model.

    Returns
    -------
    np.ndarray, shape (..., 2)
        Bearing (rad) and frequency (Hz): :func:`bearing_frequency` of every state.
    """
    s = np.asarray(state, dtype=float)
    xy, vxy = (np.asarray(a, dtype=float) for a in (carrier_xy, carrier_vxy))
    car = np.concatenate(np.broadcast_arrays(xy, vxy), axis=-1)
    shape = np.broadcast_shapes(s.shape[:-1], car.shape[:-1])
    rows_s = np.ascontiguousarray(np.broadcast_to(s, (*shape, 5)).reshape(-1, 5))
    rows_c = np.ascontiguousarray(np.broadcast_to(car, (*shape, 4)).reshape(-1, 4))
    return measure_rows(rows_s, rows_c, float(sound_speed)).reshape(*shape, 2)


__all__ = [
    "MIN_RANGE_M",
    "NOMINAL_SOUND_SPEED",
    "bearing_frequency",
    "measure_rows",
    "measurement_function",
    "wrap",
    "wrap_angle",
]
