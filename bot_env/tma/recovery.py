"""Re-initialising a diverged track: a batch fit of its latest measurements.

When the filter bank's divergence test fires (:class:`bot_env.tma.bank.FilterBank`, a
sliding-window test of the normalised innovations), its estimate no longer explains what the
sonar hears. The recursive filter cannot recover by itself: its covariance is small, so new
measurements barely move it. The track is restarted from the measurements instead: the state
``s = (x, vx, y, vy, f0)`` at the latest measurement that best explains the last
``reinit_window`` bearings and frequencies, under the filter's own model:

* constant velocity over the window (the target's acceleration noise is ignored there; its
  effect is absorbed by the variance factor below), ``s_j = (x - vx d_j, vx, y - vy d_j, vy,
  f0)`` at a measurement ``d_j`` seconds before the latest;
* residuals ``wrap(b_j - h_b(s_j)) / sigma_b`` and ``(f_j - h_f(s_j)) / sigma_f``
  (:func:`bot_env.models.measurement.measurement_function`, R of the filter);
* the filter's own prior (as :func:`bot_env.tma.priors.initial_state` starts a track): the
  range from the latest carrier position ``(|p - c| - r0) / sr`` with ``(r0, sr)`` from
  :func:`bot_env.tma.priors.range_prior` (the target law carried to now with
  ``prior_range_m: auto``), the velocity's ``vx / prior_speed_std``, ``vy / prior_speed_std``
  (``prior_velocity: zero``) or ``L^-1 (v - m_v)`` with ``(m_v, L L^T)`` the target law's
  velocity moments now (``prior_velocity: auto``, :func:`bot_env.tma.priors.velocity_prior`),
  and ``(f0 - f_latest) / prior_f0_std``.

So the fit is the maximum a posteriori state of the window under the prior a new track would
get: where the window holds little range information (a straight leg far away), the result is
a fresh track at the latest bearing; after a close pass, where the bearings sweep and the
Doppler flips, the measurements fix the state to tens of metres.

The problem is solved by Levenberg-Marquardt (:func:`scipy.optimize.least_squares`,
analytic Jacobian from :func:`bot_env.tma.pcrlb.measurement_jacobian`) from several starts
along the latest bearing (the prior range, and 250 m to 64 km by factors of 2) with the
prior's velocity (zero, or the law's mean) and with the diverged estimate's velocity, and from
the diverged estimate itself; the smallest cost wins. Its covariance is the Gauss-Newton
``(J^T J)^-1`` with the measurements' information divided by ``reinit_inflation`` and by the
reduced chi-square of their residuals when that exceeds 1 (the constant-velocity window and
the linearisation are approximations; the prior's information is not inflated). Everything is
deterministic (fixed starts, no random draw): the vector env reruns the same function on the
same numbers.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import OptimizeResult, least_squares

from bot_env.models.measurement import measurement_function, wrap_angle
from bot_env.tma.config import TMAConfig
from bot_env.tma.pcrlb import measurement_jacobian

Array = np.ndarray

#: ranges (m) of the starting points along the latest bearing
START_RANGES = tuple(250.0 * 2.0**k for k in range(9))


@dataclass(frozen=True)
class WindowFit:
    """The result of :func:`fit_window`.

    Attributes
    ----------
    mean : np.ndarray, shape (5,)
        State (x, vx, y, vy, f0) at the latest measurement (m, m/s, Hz).
    cov : np.ndarray, shape (5, 5)
        Its covariance, inflated.
    chi2 : float
        Sum of the squared normalised measurement residuals at the solution (dimensionless).
    dof : int
        Measurement residuals (2 per measurement) minus the 5 unknowns plus the 4 prior terms.
    """

    mean: Array
    cov: Array
    chi2: float
    dof: int


def _back(state: Array, lag_s: Array) -> Array:
    """States (n, 5) ``lag_s`` seconds (n,) before ``state`` (5,), at constant velocity."""
    s = np.repeat(state[None, :], lag_s.size, axis=0)
    s[:, 0] -= state[1] * lag_s
    s[:, 2] -= state[3] * lag_s
    return s


def _velocity_whitening(
    velocity_prior: tuple[Array, Array] | None,
) -> tuple[Array, Array | None]:
    """The velocity prior's mean (2,) and whitening ``L^-1`` (2, 2); None for diag(1 / sv)."""
    if velocity_prior is None:  # 0 +- sv per axis: whitening diag(1 / sv)
        return np.zeros(2), None
    # whitening L^-1, C = L L^T
    v_mean = np.asarray(velocity_prior[0], dtype=float).reshape(2)
    chol = np.linalg.cholesky(np.asarray(velocity_prior[1], dtype=float).reshape(2, 2))
    return v_mean, np.linalg.inv(chol)


def _objective(
    config: TMAConfig,
    z: Array,
    carrier: Array,
    lag: Array,
    range_prior: tuple[float, float],
    v_mean: Array,
    v_white: Array | None,
) -> tuple[Callable[[Array], Array], Callable[[Array], Array]]:
    """The normalised residuals (2 n + 4,) of a state (5,) and their Jacobian (2 n + 4, 5).

    The measurements' residuals come first, (bearing, frequency) per measurement, oldest
    first, then the prior's 4 (range, the two velocity terms, f0).
    """
    n = z.shape[0]
    sb = math.radians(config.bearing_std_deg)
    sf = config.frequency_std_hz
    sv, s0 = config.prior_speed_std_mps, config.prior_f0_std_hz
    r0, sr = float(range_prior[0]), float(range_prior[1])
    f_last = float(z[-1, 1])
    cxy, cv = carrier[:, :2], carrier[:, 2:]
    c_last = cxy[-1]
    scale = np.array([sb, sf])

    def residuals(s: Array) -> Array:
        h = measurement_function(_back(s, lag), cxy, cv, config.sound_speed)
        rb = wrap_angle(z[:, 0] - h[:, 0]) / sb
        rf = (z[:, 1] - h[:, 1]) / sf
        r = math.hypot(s[0] - c_last[0], s[2] - c_last[1])
        if v_white is None:
            prior = np.array([(r - r0) / sr, s[1] / sv, s[3] / sv, (s[4] - f_last) / s0])
        else:
            wv = v_white @ (s[[1, 3]] - v_mean)
            prior = np.array([(r - r0) / sr, wv[0], wv[1], (s[4] - f_last) / s0])
        return np.concatenate([np.column_stack([rb, rf]).ravel(), prior])

    def jacobian(s: Array) -> Array:
        h = measurement_jacobian(_back(s, lag), cxy, cv, config.sound_speed)  # (n, 2, 5)
        h[:, :, 1] -= lag[:, None] * h[:, :, 0]  # d s_j / d vx: x_j = x - vx lag
        h[:, :, 3] -= lag[:, None] * h[:, :, 2]
        # the residual is z - h: its derivative is -dh
        jac = -(h / scale[None, :, None]).reshape(2 * n, 5)
        dx, dy = s[0] - c_last[0], s[2] - c_last[1]
        r = max(math.hypot(dx, dy), 1e-9)
        prior = np.zeros((4, 5))
        prior[0, 0], prior[0, 2] = dx / (r * sr), dy / (r * sr)
        if v_white is None:
            prior[1, 1], prior[2, 3] = 1.0 / sv, 1.0 / sv
        else:
            prior[np.ix_([1, 2], [1, 3])] = v_white
        prior[3, 4] = 1.0 / s0
        return np.vstack([jac, prior])

    return residuals, jacobian


def _starts(z: Array, c_last: Array, r0: float, v_mean: Array, guess: Array | None) -> list[Array]:
    """The starting states (5,) along the latest bearing from the latest carrier position.

    At the prior range ``r0`` and :data:`START_RANGES`, each with the prior's velocity
    ``v_mean`` and the guess's, then the guess itself (a guess only if finite).
    """
    f_last = float(z[-1, 1])
    starts = []
    along = np.array([math.sin(z[-1, 0]), math.cos(z[-1, 0])])
    velocities = [v_mean]
    if guess is not None and np.all(np.isfinite(guess)):
        velocities.append(np.asarray(guess, dtype=float)[[1, 3]])
    for r in (r0, *START_RANGES):
        pos = c_last + r * along
        for v in velocities:
            starts.append(np.array([pos[0], v[0], pos[1], v[1], f_last]))
    if guess is not None and np.all(np.isfinite(guess)):
        starts.append(np.asarray(guess, dtype=float).copy())
    return starts


def _solve(
    residuals: Callable[[Array], Array],
    jacobian: Callable[[Array], Array],
    starts: list[Array],
) -> OptimizeResult | None:
    """The finite Levenberg-Marquardt solution of smallest cost over ``starts``, or None."""
    best = None
    for x0 in starts:
        try:
            sol = least_squares(residuals, x0, jac=jacobian, method="lm", x_scale="jac")
        except (ValueError, np.linalg.LinAlgError):
            continue
        if np.all(np.isfinite(sol.x)) and np.isfinite(sol.cost):
            if best is None or sol.cost < best.cost:
                best = sol
    return best


def _window_fit(config: TMAConfig, x: Array, jac: Array, res: Array, n: int) -> WindowFit | None:
    """The fit at the solution ``x``: chi-square and Gauss-Newton covariance.

    ``jac`` (2 n + 4, 5) and ``res`` (2 n + 4,) are the Jacobian and residuals at ``x``;
    None when the information is singular or the result not finite.
    """
    chi2 = float(res[: 2 * n] @ res[: 2 * n])
    dof = jac.shape[0] - 5
    # the measurements' information, deflated; the prior's as it is
    deflate = config.reinit_inflation * max(1.0, chi2 / max(dof, 1))
    info = jac[: 2 * n].T @ jac[: 2 * n] / deflate + jac[2 * n :].T @ jac[2 * n :]
    try:
        cov = np.linalg.inv(info)
    except np.linalg.LinAlgError:
        return None
    cov = 0.5 * (cov + cov.T)
    if not (np.all(np.isfinite(cov)) and np.all(np.isfinite(x))):
        return None
    return WindowFit(mean=x.copy(), cov=cov, chi2=chi2, dof=dof)


def fit_window(
    config: TMAConfig,
    dt: float,
    z: Array,
    carrier: Array,
    steps: Array,
    range_prior: tuple[float, float],
    guess: Array | None = None,
    velocity_prior: tuple[Array, Array] | None = None,
) -> WindowFit | None:
    """The state at the latest of ``n`` measurements that best explains them all.

    Parameters
    ----------
    config : TMAConfig
        Noise levels, prior spreads (velocity, f0), sound speed and ``reinit_inflation``.
    dt : float
        Time step (s).
    z : np.ndarray, shape (n, 2)
        Bearings (rad) and frequencies (Hz), oldest first.
    carrier : np.ndarray, shape (n, 4)
        Carrier (x, y, vx, vy) at each measurement (m, m/s).
    steps : np.ndarray of int, shape (n,)
        Time index of each measurement (increasing).
    range_prior : (float, float)
        Prior range r0 and its standard deviation sr (m) from the latest carrier position.
    guess : np.ndarray, shape (5,), optional
        An extra starting point (the diverged estimate).
    velocity_prior : (np.ndarray (2,), np.ndarray (2, 2)), optional
        Prior mean (m/s) and positive definite covariance (m^2/s^2) of the velocity
        (``prior_velocity: auto``); None: 0 +- ``config.prior_speed_std_mps`` per axis
        (``prior_velocity: zero``).

    Returns
    -------
    WindowFit or None
        None when there are fewer than 3 measurements or no start gives a finite,
        invertible solution.
    """
    z = np.asarray(z, dtype=float)
    carrier = np.asarray(carrier, dtype=float)
    n = z.shape[0]
    if n < 3:
        return None
    lag = (float(steps[-1]) - np.asarray(steps, dtype=float)) * dt
    v_mean, v_white = _velocity_whitening(velocity_prior)
    residuals, jacobian = _objective(config, z, carrier, lag, range_prior, v_mean, v_white)
    starts = _starts(z, carrier[-1, :2], float(range_prior[0]), v_mean, guess)
    best = _solve(residuals, jacobian, starts)
    if best is None:
        return None
    return _window_fit(config, best.x, jacobian(best.x), residuals(best.x), n)


__all__ = ["START_RANGES", "WindowFit", "fit_window"]
