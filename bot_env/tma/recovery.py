"""Re-initialising a diverged track: a batch fit of its latest measurements.

A track that trips the bank's divergence test restarts from the maximum a posteriori state
``s = (x, vx, y, vy, f0)`` at the latest of its last ``reinit_window`` measurements, under the
filter's own model and the prior a new track would get (docs/benchmarks.md, "Divergence"):

* constant velocity over the window: ``s_j = (x - vx d_j, vx, y - vy d_j, vy, f0)`` at ``d_j``
  seconds before the latest measurement;
* residuals ``wrap(b_j - h_b(s_j)) / sigma_b`` and ``(f_j - h_f(s_j)) / sigma_f``;
* prior terms ``(|p - c| - r0) / sr`` (:func:`bot_env.tma.priors.range_prior`), the velocity
  whitened by its prior (:func:`bot_env.tma.priors.velocity_prior`) and ``(f0 - f_latest) /
  prior_f0_std``.

Levenberg-Marquardt from fixed starts along the latest bearing and from the diverged estimate
(the smallest cost wins); the covariance is Gauss-Newton's with the measurements' information
divided by ``reinit_inflation`` and by their reduced chi-square when above 1. Deterministic.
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
    mean, cov : np.ndarray, shapes (5,), (5, 5)
        State (x, vx, y, vy, f0) at the latest measurement (m, m/s, Hz), its inflated covariance.
    chi2, dof : float, int
        Sum of the squared normalised measurement residuals at the solution; the residuals (2
        per measurement) minus the 5 unknowns plus the 4 prior terms.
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


def _velocity_whitening(velocity_prior: tuple[Array, Array] | None) -> tuple[Array, Array | None]:
    """The velocity prior's mean (2,) and whitening ``L^-1`` (2, 2); None for diag(1 / sv)."""
    if velocity_prior is None:  # 0 +- sv per axis: whitening diag(1 / sv)
        return np.zeros(2), None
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
    """The normalised residuals (2 n + 4,) of a state (5,), measurements first; their Jacobian."""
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
    """Starts (5,) along the latest bearing (the prior's and the guess's velocity), the guess."""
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
    residuals: Callable[[Array], Array], jacobian: Callable[[Array], Array], starts: list[Array]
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
    """The fit at ``x`` from its Jacobian and residuals; None if singular or not finite."""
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
    config, dt : TMAConfig, float
        Noise levels, prior spreads, sound speed and ``reinit_inflation``; the time step (s).
    z, carrier, steps : np.ndarray, shapes (n, 2), (n, 4), (n,)
        Bearings (rad) and frequencies (Hz), oldest first; the carrier (x, y, vx, vy) (m, m/s)
        and the (increasing) time index at each.
    range_prior : (float, float)
        Prior range r0 and its standard deviation sr (m) from the latest carrier position.
    guess : np.ndarray, shape (5,), optional
        An extra starting point (the diverged estimate).
    velocity_prior : (np.ndarray (2,), np.ndarray (2, 2)), optional
        Prior mean (m/s) and positive definite covariance (m^2/s^2) of the velocity; None:
        0 +- ``config.prior_speed_std_mps`` per axis.

    Returns
    -------
    WindowFit or None
        None with fewer than 3 measurements or no finite, invertible solution.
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
