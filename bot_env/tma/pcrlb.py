"""The posterior Cramer-Rao lower bound (PCRLB) of the TMA problem.

The recursion of Tichavsky, Muravchik and Nehorai (IEEE Trans. Signal Processing 46(5), 1998)
for a linear Gaussian process, ``J_{k+1} = (Q + F J_k^{-1} F^T)^{-1} + pd_k H^T R^{-1} H``,
with ``H`` the measurement Jacobian at the true state (the bound along the true trajectory)
and the detection probability ``pd_k`` as an information-reduction factor, run in covariance
form (``B = J^{-1}``, the matrix-inversion lemma), which stays well conditioned for a state in
m, m/s and Hz. For a linear ``h`` it is the Kalman filter's covariance (docs/benchmarks.md).
"""

from __future__ import annotations

import numpy as np

from bot_env.models.measurement import NOMINAL_SOUND_SPEED

Array = np.ndarray

#: smallest range (m) in the Jacobian, as in the measurement model's range rate
MIN_RANGE = 1e-9


def measurement_jacobian(
    state: Array, carrier_xy: Array, carrier_vxy: Array, sound_speed: float = NOMINAL_SOUND_SPEED
) -> Array:
    """Jacobian of the bearing and Doppler frequency with respect to ``(x, vx, y, vy, f0)``.

    The measurement is :func:`bot_env.models.measurement.measurement_function`: bearing
    ``b = atan2(dx, dy)`` and frequency ``f = f0 (1 - rdot / c)`` with ``d = target - carrier``,
    ``u = target velocity - carrier velocity``, ``r = |d|``, ``rdot = d . u / r``; the bearing
    depends on the position only, and ``df/d. = -(f0 / c) drdot/d.`` but for ``f0``.

    Parameters
    ----------
    state : np.ndarray, shape (..., 5)
        Target states (x, vx, y, vy, f0) in m, m/s, Hz.
    carrier_xy, carrier_vxy, sound_speed : np.ndarray (..., 2), np.ndarray (..., 2), float
        Carrier position (m) and velocity (m/s), broadcast against ``state``; c (m/s).

    Returns
    -------
    np.ndarray, shape (..., 2, 5)
        Rows: bearing (rad per unit of each state component), frequency (Hz per unit).
    """
    s = np.asarray(state, dtype=float)
    c = np.asarray(carrier_xy, dtype=float)
    cv = np.asarray(carrier_vxy, dtype=float)
    dx, dy = s[..., 0] - c[..., 0], s[..., 2] - c[..., 1]
    ux, uy = s[..., 1] - cv[..., 0], s[..., 3] - cv[..., 1]
    r = np.maximum(np.hypot(dx, dy), MIN_RANGE)
    rdot = (dx * ux + dy * uy) / r
    k = -s[..., 4] / sound_speed
    shape = np.broadcast(dx, dy, ux, k).shape
    jac = np.zeros((*shape, 2, 5))
    jac[..., 0, 0] = dy / r**2
    jac[..., 0, 2] = -dx / r**2
    jac[..., 1, 0] = k * (ux - rdot * dx / r) / r
    jac[..., 1, 1] = k * dx / r
    jac[..., 1, 2] = k * (uy - rdot * dy / r) / r
    jac[..., 1, 3] = k * dy / r
    jac[..., 1, 4] = 1.0 - rdot / sound_speed
    return jac


def pcrlb_recursion(
    p0: Array, transition: Array, q: Array, jacobians: Array, r: Array, pd: Array
) -> Array:
    """The PCRLB ``J_k^{-1}`` of a linear Gaussian process with linearised measurements.

    Parameters
    ----------
    p0 : np.ndarray, shape (n, n)
        ``J_0^{-1}``: the covariance of the prior at step 0 (positive definite).
    transition, q : np.ndarray, shape (n, n)
        F and the process noise covariance Q of one step.
    jacobians : np.ndarray, shape (T, m, n)
        Measurement Jacobian ``H_k`` at the true state of step ``k`` (row 0 unused).
    r : np.ndarray, shape (m, m)
        Measurement noise covariance.
    pd : np.ndarray, shape (T,)
        Detection probability of each step in [0, 1] (entry 0 unused).

    Returns
    -------
    np.ndarray, shape (T, n, n)
        The bound at each step (entry 0 is ``p0``), in the units of the state squared.
    """
    p0, f, q, h_all, r, pd = (
        np.asarray(a, dtype=float) for a in (p0, transition, q, jacobians, r, pd)
    )
    steps = h_all.shape[0]
    if pd.shape != (steps,) or np.any(pd < 0.0) or np.any(pd > 1.0):
        raise ValueError(f"pd: expected {steps} probabilities in [0, 1], got {pd!r}")
    out = np.empty((steps, *p0.shape))
    b = 0.5 * (p0 + p0.T)
    out[0] = b
    for k in range(1, steps):
        b = f @ b @ f.T + q
        if pd[k] > 0.0:
            h = h_all[k]
            hb = h @ b
            s = hb @ h.T + r / pd[k]
            b = b - hb.T @ np.linalg.solve(s, hb)
        b = 0.5 * (b + b.T)
        out[k] = b
    return out


def tma_pcrlb(
    truth: Array,
    carrier: Array,
    p0: Array,
    pd: Array,
    transition: Array,
    q: Array,
    r: Array,
    sound_speed: float = NOMINAL_SOUND_SPEED,
) -> Array:
    """The PCRLB of the 5-D TMA state along a true trajectory, from the filter's first step.

    Parameters
    ----------
    truth : np.ndarray, shape (T, 5)
        True states (x, vx, y, vy, f0) at steps 0..T-1 (m, m/s, Hz); step 0: the track starts.
    carrier : np.ndarray, shape (T, 4)
        Carrier (x, y, vx, vy) at those steps (m, m/s).
    p0, pd : np.ndarray, shapes (5, 5), (T,)
        As for :func:`pcrlb_recursion` (``p0``: the filter's initial covariance).
    transition, q : np.ndarray, shape (5, 5)
        The true process: F and Q of one step.
    r, sound_speed : np.ndarray (2, 2), float
        Measurement noise covariance (rad^2, Hz^2); c (m/s).

    Returns
    -------
    np.ndarray, shape (T, 5, 5)
        The bound at each step; ``[k][[0, 2]][:, [0, 2]]`` is the position block (m^2).
    """
    truth = np.asarray(truth, dtype=float)
    carrier = np.asarray(carrier, dtype=float)
    if truth.ndim != 2 or truth.shape[1] != 5 or carrier.shape != (truth.shape[0], 4):
        raise ValueError(
            f"truth, carrier: expected shapes (T, 5) and (T, 4), got {truth.shape} and "
            f"{carrier.shape}"
        )
    jac = measurement_jacobian(truth, carrier[:, :2], carrier[:, 2:], sound_speed)
    return pcrlb_recursion(p0, transition, q, jac, r, pd)


__all__ = ["measurement_jacobian", "pcrlb_recursion", "tma_pcrlb"]
