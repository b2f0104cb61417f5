"""filterpy's ``UnscentedKalmanFilter`` as the TMA's reference filter (``tma.kernel: filterpy``).

The numba kernel's predict and update through filterpy, one filter at a time, with the same
model, acceptance test and NIS (:mod:`bot_env.tma.ukf_kernel`). Of filterpy's ``predict()`` only
``compute_process_sigmas`` and ``unscented_transform`` run: the prior's sigma points are drawn
in :meth:`FilterpyUKF.update_rows`, after the prior was symmetrised and checked.
"""

from __future__ import annotations

import math

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter, unscented_transform
from numpy.linalg import LinAlgError

from bot_env.models.measurement import measurement_function, wrap
from bot_env.tma.config import TMAConfig
from bot_env.tma.model import MEAS_DIM, STATE_DIM
from bot_env.tma.ukf_kernel import INPUT_NOT_PD, RAISED, check_rows, nis_of

Array = np.ndarray


def measurement_residual(a: Array, b: Array) -> Array:
    """``a - b`` for measurements, with the bearing difference wrapped to [-pi, pi)."""
    y = np.subtract(a, b)
    y[0] = wrap(float(y[0]))
    return y


def measurement_mean(sigmas: Array, weights: Array) -> Array:
    """Weighted mean (2,) of measurement sigma points (2n + 1, 2): circular for the bearing.

    ``atan2(sum W sin b, sum W cos b)`` wrapped to [-pi, pi) (rad), and ``sum W f`` (Hz), with
    the mean weights ``weights`` (2n + 1,).
    """
    s = np.dot(weights, np.sin(sigmas[:, 0]))
    c = np.dot(weights, np.cos(sigmas[:, 0]))
    return np.array([wrap(math.atan2(s, c)), np.dot(weights, sigmas[:, 1])])


class _LinearTransition:
    """``f(x, dt) = F x``: filterpy's process function, picklable (a lambda is not)."""

    def __init__(self, transition: Array) -> None:
        self.transition = transition

    def __call__(self, s: Array, dt: float) -> Array:
        return self.transition @ s


class _Measurement:
    """filterpy's ``hx(x, carrier)``: :func:`~bot_env.models.measurement.measurement_function`."""

    def __init__(self, sound_speed: float) -> None:
        self.sound_speed = sound_speed

    def __call__(self, s: Array, carrier: Array) -> Array:
        return measurement_function(s, carrier[:2], carrier[2:], self.sound_speed)


class FilterpyUKF:
    """filterpy's UKF on the TMA state, row by row (the reference kernel).

    Parameters
    ----------
    config, dt : TMAConfig, float
        Sigma-point parameters and sound speed; the time step of a predict (s).
    transition, q, r_cov, lam
        As for :class:`bot_env.tma.ukf_kernel.NumbaUKF`.
    """

    def __init__(
        self, config: TMAConfig, dt: float, transition: Array, q: Array, r_cov: Array, lam: float
    ) -> None:
        self.dt = dt
        self.lam = lam
        #: filterpy's filter of each target (its ``Q``), in target order
        self.ukfs: list[UnscentedKalmanFilter] = []
        for qk in q:
            points = MerweScaledSigmaPoints(
                STATE_DIM, alpha=config.alpha, beta=config.beta, kappa=config.kappa
            )
            ukf = UnscentedKalmanFilter(
                dim_x=STATE_DIM,
                dim_z=MEAS_DIM,
                dt=dt,
                hx=_Measurement(float(config.sound_speed)),
                fx=_LinearTransition(transition),
                points=points,
                z_mean_fn=measurement_mean,
                residual_z=measurement_residual,
            )
            ukf.Q = qk.copy()
            ukf.R = r_cov.copy()
            self.ukfs.append(ukf)

    def predict_rows(
        self, x: Array, p: Array, rows: Array, q_index: Array
    ) -> tuple[Array, Array, np.ndarray]:
        """As :func:`bot_env.tma.ukf_kernel.predict_rows`, through filterpy."""
        x, p, q_index = x[rows], p[rows], q_index[rows]
        xo, po = x.copy(), p.copy()
        raw = np.zeros(len(x), dtype=bool)
        for j in range(len(x)):
            ukf = self.ukfs[int(q_index[j])]
            ukf.x, ukf.P = x[j].copy(), p[j].copy()
            try:
                ukf.compute_process_sigmas(self.dt)
            except LinAlgError:
                continue
            xo[j], po[j] = unscented_transform(
                ukf.sigmas_f, ukf.Wm, ukf.Wc, ukf.Q, ukf.x_mean, ukf.residual_x
            )
            raw[j] = True
        return self._checked(xo, po, raw)

    def update_rows(
        self, x: Array, p: Array, rows: Array, z: Array, carrier: Array, q_index: Array
    ) -> tuple[Array, Array, np.ndarray, Array]:
        """As :func:`bot_env.tma.ukf_kernel.update_rows`, through filterpy."""
        x, p, q_index = x[rows], p[rows], q_index[rows]
        xo, po = x.copy(), p.copy()
        raw = np.zeros(len(x), dtype=bool)
        raised = np.zeros(len(x), dtype=bool)
        nis = np.full(len(x), math.nan)
        for j in range(len(x)):
            ukf = self.ukfs[int(q_index[j])]
            ukf.x, ukf.P = x[j].copy(), p[j].copy()
            try:
                ukf.sigmas_f = ukf.points_fn.sigma_points(ukf.x, ukf.P)
            except LinAlgError:
                continue
            try:
                ukf.update(z[j], carrier=carrier[j])
            except LinAlgError:  # singular innovation covariance
                raised[j] = True
                continue
            nis[j] = nis_of(float(ukf.y[0]), float(ukf.y[1]), ukf.SI)
            xo[j], po[j] = ukf.x, ukf.P
            raw[j] = True
        xo, po, status = self._checked(xo, po, raw)
        status[raised] = RAISED
        return xo, po, status, nis

    def _checked(self, x: Array, p: Array, raw: np.ndarray) -> tuple[Array, Array, np.ndarray]:
        """The acceptance test of every computed row; :data:`INPUT_NOT_PD` for the others."""
        ps, status = check_rows(np.ascontiguousarray(x), np.ascontiguousarray(p), self.lam)
        status[~raw] = INPUT_NOT_PD
        ps[~raw] = p[~raw]
        return x, ps, status


__all__ = ["FilterpyUKF", "measurement_mean", "measurement_residual"]
