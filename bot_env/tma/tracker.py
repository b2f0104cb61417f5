"""The carrier's onboard target-motion analysis (TMA): an Unscented Kalman filter.

State ``(x, vx, y, vy, f0)``: target position (m, x east, y north), velocity (m/s) and the rest
frequency of its tonal (Hz). Process model: the nearly-constant-velocity law of
:class:`bot_env.models.targets.NCVTargetModel` for the kinematics and a slow random walk of
``f0``. Measurement: the bearing (rad, clockwise from north) and the received,
Doppler-shifted frequency ``f0 (1 - rdot / c)`` (Hz), taken by the carrier whose position and
velocity at that time are known.

The reference implementation is filterpy's ``UnscentedKalmanFilter`` with
``MerweScaledSigmaPoints``; ``TMAConfig(kernel="numba")`` runs a numba port of the same
mathematics (:mod:`bot_env.tma.numba_kernel`), equal to rounding.

Robustness: after every predict and update the covariance is symmetrised and tested with the
Cholesky factorisation the next sigma-point draw needs. A covariance that is not positive
definite (or not finite) is repaired - eigenvalues of its correlation matrix clipped to a small
positive floor, or, failing that, the last good covariance inflated - and a mean that is not
finite is replaced by the last good one. Each repaired predict or update counts once in
:attr:`TargetTracker.repairs` and sets :attr:`TargetTracker.last_step_repaired`, so no NaN ever
leaves the tracker.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Protocol

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter, unscented_transform
from numpy.linalg import LinAlgError
from scipy.linalg import block_diag, cholesky

from bot_env.models.geometry import wrap_angle
from bot_env.models.sensor import measurement_function
from bot_env.models.targets import NCVTargetModel
from bot_env.tma.config import TMAConfig
from bot_env.validation import ConfigError, as_float

STATE_DIM = 5
MEAS_DIM = 2

# kernel status codes, the same as in bot_env.tma.numba_kernel (not imported: numba is lazy)
OK, INPUT_NOT_PD, OUTPUT_NOT_FINITE, OUTPUT_NOT_PD = 0, 1, 2, 3

#: floor of the eigenvalues of the correlation matrix in a repair (dimensionless)
REPAIR_EIGEN_FLOOR = 1e-8
#: factor applied to the last good covariance when a repair falls back to it
FALLBACK_INFLATION = 2.0

Array = np.ndarray
KernelResult = tuple[Array, Array, int]


# --------------------------------------------------------------------------------------------
# the model
# --------------------------------------------------------------------------------------------


def measurement_residual(a: Array, b: Array) -> Array:
    """``a - b`` for measurements, with the bearing difference wrapped to [-pi, pi)."""
    y = np.subtract(a, b)
    y[0] = wrap_angle(y[0])
    return y


def measurement_mean(sigmas: Array, weights: Array) -> Array:
    """Weighted mean of measurement sigma points: circular for the bearing.

    Parameters
    ----------
    sigmas : np.ndarray, shape (2n + 1, 2)
        Bearing (rad) and frequency (Hz) of each sigma point.
    weights : np.ndarray, shape (2n + 1,)
        Mean weights ``Wm`` (they sum to 1 and may be negative).

    Returns
    -------
    np.ndarray, shape (2,)
        ``atan2(sum W sin b, sum W cos b)`` wrapped to [-pi, pi), and ``sum W f``.
    """
    s = np.dot(weights, np.sin(sigmas[:, 0]))
    c = np.dot(weights, np.cos(sigmas[:, 0]))
    return np.array([float(wrap_angle(math.atan2(s, c))), np.dot(weights, sigmas[:, 1])])


def filter_process_noise(config: TMAConfig, sigma_eps: float | None) -> float:
    """The filter's acceleration noise (m/s^2): ``config.sigma_eps`` if set, else ``sigma_eps``.

    Raises ConfigError when neither is given.
    """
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
    ``F_ncv`` and ``K`` of :class:`~bot_env.models.targets.NCVTargetModel`. ``sigma_eps``
    (m/s^2) is ``config.sigma_eps`` when that is set (an explicit override), else the argument
    (the target model's); one of the two must be given.
    """
    model = NCVTargetModel(dt=dt, sigma_eps=filter_process_noise(config, sigma_eps))
    transition = block_diag(model.transition, np.eye(1))
    q = block_diag(model.process_covariance, np.array([[config.f0_drift_std_hz**2]]))
    return transition, q


def measurement_covariance(config: TMAConfig) -> Array:
    """R (2, 2): ``diag(bearing_std^2 (rad^2), frequency_std^2 (Hz^2))``."""
    return np.diag([math.radians(config.bearing_std_deg) ** 2, config.frequency_std_hz**2])


def initial_state(
    config: TMAConfig, carrier_xy: Array, bearing_rad: float, frequency_hz: float
) -> tuple[Array, Array]:
    """Prior mean (5,) and covariance (5, 5) from a first bearing and frequency.

    The position is put at ``prior_range_m`` along the bearing, with standard deviation
    ``prior_range_std_m`` along it and ``prior_range_m * bearing_std`` (rad) across it; the
    velocity is 0 with ``prior_speed_std_mps`` on each component; ``f0`` is the measured
    frequency with ``prior_f0_std_hz``.
    """
    along = np.array([math.sin(bearing_rad), math.cos(bearing_rad)])
    across = np.array([along[1], -along[0]])
    r0 = config.prior_range_m
    pos = np.asarray(carrier_xy, dtype=float) + r0 * along
    cross_std = r0 * math.radians(config.bearing_std_deg)
    pos_cov = config.prior_range_std_m**2 * np.outer(along, along)
    pos_cov += cross_std**2 * np.outer(across, across)
    x = np.array([pos[0], 0.0, pos[1], 0.0, float(frequency_hz)])
    p = np.zeros((STATE_DIM, STATE_DIM))
    p[np.ix_([0, 2], [0, 2])] = pos_cov
    p[1, 1] = p[3, 3] = config.prior_speed_std_mps**2
    p[4, 4] = config.prior_f0_std_hz**2
    return x, p


def sigma_lambda(config: TMAConfig, n: int = STATE_DIM) -> float:
    """``lambda = alpha^2 (n + kappa) - n`` of the Merwe scaled sigma points."""
    return config.alpha**2 * (n + config.kappa) - n


def has_sigma_points(p: Array, lam: float) -> bool:
    """True when ``(n + lam) P`` is finite and has a Cholesky factor (scipy, as filterpy)."""
    if not np.all(np.isfinite(p)):
        return False
    try:
        cholesky((p.shape[0] + lam) * p, check_finite=False)
    except LinAlgError:
        return False
    return True


def repair_covariance(p: Array, floor: float = REPAIR_EIGEN_FLOOR) -> Array | None:
    """Nearest-looking positive definite covariance, or None when ``p`` is beyond repair.

    The matrix is symmetrised and scaled to a correlation matrix by its standard deviations
    (so that m^2, (m/s)^2 and Hz^2 entries are treated alike); the eigenvalues of that matrix
    are clipped to ``floor`` times the largest, and the result is scaled back.

    Parameters
    ----------
    p : np.ndarray, shape (n, n)
    floor : float
        Relative eigenvalue floor (dimensionless).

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


# --------------------------------------------------------------------------------------------
# kernels: one predict or update on (x, P), returning (x, P, status)
# --------------------------------------------------------------------------------------------


def _symmetrise_and_check(x: Array, p: Array, lam: float) -> KernelResult:
    """Symmetrised P and the status of (x, P) (as ``numba_kernel._symmetrise_and_check``)."""
    p = 0.5 * (p + p.T)
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(p))):
        return x, p, OUTPUT_NOT_FINITE
    if not has_sigma_points(p, lam):
        return x, p, OUTPUT_NOT_PD
    return x, p, OK


class _LinearTransition:
    """``f(x, dt) = F x``: filterpy's process function, picklable (a lambda is not)."""

    def __init__(self, transition: Array) -> None:
        self.transition = transition

    def __call__(self, s: Array, dt: float) -> Array:
        return self.transition @ s


class _FilterpyKernel:
    """filterpy's ``UnscentedKalmanFilter`` on the TMA state (the reference kernel).

    filterpy's ``predict()`` is ``compute_process_sigmas`` + ``unscented_transform`` + a new
    draw of sigma points from the prior. Only the first two are called here: the prior's
    sigma points are drawn in :meth:`update`, after the prior covariance has been symmetrised
    and checked, so that filterpy's Cholesky never sees an unchecked matrix.
    """

    def __init__(self, config: TMAConfig, dt: float, transition: Array, q: Array, r: Array) -> None:
        self.dt = dt
        self.lam = sigma_lambda(config)
        self.sound_speed = config.sound_speed
        points = MerweScaledSigmaPoints(
            STATE_DIM, alpha=config.alpha, beta=config.beta, kappa=config.kappa
        )
        self.ukf = UnscentedKalmanFilter(
            dim_x=STATE_DIM,
            dim_z=MEAS_DIM,
            dt=dt,
            hx=self._hx,
            fx=_LinearTransition(transition),
            points=points,
            z_mean_fn=measurement_mean,
            residual_z=measurement_residual,
        )
        self.ukf.Q = q.copy()
        self.ukf.R = r.copy()

    def _hx(self, s: Array, carrier_xy: Array, carrier_vxy: Array) -> Array:
        return measurement_function(s, carrier_xy, carrier_vxy, self.sound_speed)

    def predict(self, x: Array, p: Array) -> KernelResult:
        ukf = self.ukf
        ukf.x, ukf.P = x.copy(), p.copy()
        try:
            ukf.compute_process_sigmas(self.dt)
        except LinAlgError:
            return x, p, INPUT_NOT_PD
        xp, pp = unscented_transform(
            ukf.sigmas_f, ukf.Wm, ukf.Wc, ukf.Q, ukf.x_mean, ukf.residual_x
        )
        return _symmetrise_and_check(xp, pp, self.lam)

    def update(self, x: Array, p: Array, z: Array, carrier: Array) -> KernelResult:
        ukf = self.ukf
        ukf.x, ukf.P = x.copy(), p.copy()
        try:
            ukf.sigmas_f = ukf.points_fn.sigma_points(ukf.x, ukf.P)
        except LinAlgError:
            return x, p, INPUT_NOT_PD
        try:
            ukf.update(z, carrier_xy=carrier[:2], carrier_vxy=carrier[2:])
        except LinAlgError:  # singular innovation covariance
            return x, p, OUTPUT_NOT_FINITE
        return _symmetrise_and_check(ukf.x, ukf.P, self.lam)


class _NumbaKernel:
    """The numba port (:mod:`bot_env.tma.numba_kernel`); compiled on first use."""

    def __init__(self, config: TMAConfig, dt: float, transition: Array, q: Array, r: Array) -> None:
        points = MerweScaledSigmaPoints(
            STATE_DIM, alpha=config.alpha, beta=config.beta, kappa=config.kappa
        )
        self.wm = np.ascontiguousarray(points.Wm, dtype=float)
        self.wc = np.ascontiguousarray(points.Wc, dtype=float)
        self.lam = sigma_lambda(config)
        self.sound_speed = float(config.sound_speed)
        self.transition = np.ascontiguousarray(transition, dtype=float)
        self.q = np.ascontiguousarray(q, dtype=float)
        self.r = np.ascontiguousarray(r, dtype=float)

    def predict(self, x: Array, p: Array) -> KernelResult:
        from bot_env.tma import numba_kernel  # imports numba; compiles on first use

        return numba_kernel.ukf_predict(x, p, self.transition, self.q, self.wm, self.wc, self.lam)

    def update(self, x: Array, p: Array, z: Array, carrier: Array) -> KernelResult:
        from bot_env.tma import numba_kernel

        try:
            return numba_kernel.ukf_update(
                x, p, z, self.r, carrier, self.sound_speed, self.wm, self.wc, self.lam
            )
        except LinAlgError:  # singular innovation covariance
            return x, p, OUTPUT_NOT_FINITE


class _Kernel(Protocol):
    def predict(self, x: Array, p: Array) -> KernelResult: ...
    def update(self, x: Array, p: Array, z: Array, carrier: Array) -> KernelResult: ...


_KERNELS: dict[str, Callable[..., _Kernel]] = {"filterpy": _FilterpyKernel, "numba": _NumbaKernel}


# --------------------------------------------------------------------------------------------
# the tracker
# --------------------------------------------------------------------------------------------


class TargetTracker:
    """Onboard TMA of one target: a UKF on (x, vx, y, vy, f0) from bearings and frequencies.

    Parameters
    ----------
    config : TMAConfig, optional
        Noise levels, prior, sigma-point parameters and kernel (defaults if None).
    dt : float
        Time step of :meth:`predict` (s).
    sigma_eps : float, optional
        Acceleration noise (m/s^2) of the target's motion model, used when ``config.sigma_eps``
        is None (the default): the filter then assumes the target's own law. An explicit
        ``config.sigma_eps`` overrides it (a mismatched filter, on purpose).

    Attributes
    ----------
    config : TMAConfig
    dt : float
    repairs : int
        Number of predicts and updates whose result had to be repaired since construction.
    last_step_repaired : bool
        True when the last step (a :meth:`predict` and the updates after it) was repaired.

    Notes
    -----
    With ``kernel="numba"`` the first predict and update compile the kernel (a few seconds,
    once per process).
    """

    def __init__(
        self, config: TMAConfig | None = None, dt: float = 60.0, sigma_eps: float | None = None
    ) -> None:
        self.config = TMAConfig() if config is None else config
        self.dt = as_float(dt, "tma.dt", gt=0, unit="s")
        if sigma_eps is not None:
            sigma_eps = as_float(sigma_eps, "sigma_eps", ge=0, unit="m/s^2")
        transition, q = process_model(self.config, self.dt, sigma_eps)
        #: process noise of the filter's motion model (m/s^2): the config's, else the target's
        self.sigma_eps = filter_process_noise(self.config, sigma_eps)
        self._r = measurement_covariance(self.config)
        self._lam = sigma_lambda(self.config)
        self._kernel = _KERNELS[self.config.kernel](self.config, self.dt, transition, q, self._r)
        self._x: Array | None = None
        self._p: Array | None = None
        self._good_x: Array | None = None
        self._good_p: Array | None = None
        self.repairs = 0
        self.last_step_repaired = False

    # ---- state --------------------------------------------------------------------------

    @property
    def initialized(self) -> bool:
        """False until :meth:`initialize` (or :meth:`set_state`) has been called."""
        return self._x is not None

    @property
    def mean(self) -> Array:
        """State estimate (x, vx, y, vy, f0), shape (5,), in m, m/s, Hz (a copy)."""
        return self._state()[0].copy()

    @property
    def cov(self) -> Array:
        """State covariance, shape (5, 5) (a copy)."""
        return self._state()[1].copy()

    @property
    def position_cov(self) -> Array:
        """Covariance of the position (x, y), shape (2, 2), m^2 (a copy)."""
        return self._state()[1][np.ix_([0, 2], [0, 2])].copy()

    def initialize(self, carrier_xy: Sequence[float], bearing: float, frequency: float) -> None:
        """Start the track from a first bearing (rad) and frequency (Hz).

        Parameters
        ----------
        carrier_xy : array_like, shape (2,)
            Carrier position (m) at the time of the measurement.
        bearing : float
            Measured bearing (rad, clockwise from north).
        frequency : float
            Measured frequency (Hz); the prior mean of f0.
        """
        cxy = self._finite_vector(carrier_xy, 2, "carrier_xy")
        b, f = self._finite_measurement(bearing, frequency)
        x, p = initial_state(self.config, cxy, b, f)
        self._x, self._p = x, p
        self._good_x, self._good_p = x.copy(), p.copy()
        self.last_step_repaired = False

    def set_state(self, mean: Sequence[float], cov: Array) -> None:
        """Overwrite the estimate (for checkpoints and tests).

        Parameters
        ----------
        mean : array_like, shape (5,)
            Finite state.
        cov : array_like, shape (5, 5)
            Finite covariance. It is not checked for positive definiteness here: one that is
            not is repaired (and counted) by the next predict or update.
        """
        x = self._finite_vector(mean, STATE_DIM, "mean")
        p = np.array(cov, dtype=float)
        if p.shape != (STATE_DIM, STATE_DIM) or not np.all(np.isfinite(p)):
            raise ValueError(f"cov: expected a finite (5, 5) array, got {cov!r}")
        self._x, self._p = x, p
        if has_sigma_points(0.5 * (p + p.T), self._lam):
            self._good_x, self._good_p = x.copy(), 0.5 * (p + p.T)
        elif self._good_x is None:
            self._good_x, self._good_p = x.copy(), self._default_cov()

    # ---- filtering ----------------------------------------------------------------------

    def predict(self) -> None:
        """Advance the estimate by ``dt`` (NCV kinematics, f0 random walk)."""
        self._state()
        self.last_step_repaired = False
        self._advance(self._kernel.predict)

    def update(
        self,
        bearing: float,
        frequency: float,
        carrier_xy: Sequence[float],
        carrier_vxy: Sequence[float],
    ) -> None:
        """Correct the estimate with one measurement.

        Parameters
        ----------
        bearing : float
            Measured bearing (rad, clockwise from north).
        frequency : float
            Measured received frequency (Hz).
        carrier_xy, carrier_vxy : array_like, shape (2,)
            Carrier position (m) and velocity (m/s) at the measurement time.
        """
        self._state()
        z = np.array(self._finite_measurement(bearing, frequency))
        carrier = self._carrier_state(carrier_xy, carrier_vxy)
        self._advance(lambda x, p: self._kernel.update(x, p, z, carrier))

    def step(
        self,
        measurement: tuple[float, float] | None,
        carrier_xy: Sequence[float],
        carrier_vxy: Sequence[float],
    ) -> None:
        """One time step: :meth:`predict`, then :meth:`update` if there is a measurement.

        Before the track exists, the first measurement initialises it (no predict) and a step
        without a measurement does nothing.

        Parameters
        ----------
        measurement : (bearing rad, frequency Hz) or None
            The measurement at the end of the step, if the target was detected.
        carrier_xy, carrier_vxy : array_like, shape (2,)
            Carrier position (m) and velocity (m/s) at the end of the step.
        """
        if not self.initialized:
            if measurement is not None:
                self.initialize(carrier_xy, *measurement)
            return
        self.predict()
        if measurement is not None:
            self.update(measurement[0], measurement[1], carrier_xy, carrier_vxy)

    # ---- internals ----------------------------------------------------------------------

    def _state(self) -> tuple[Array, Array]:
        if self._x is None or self._p is None:
            raise RuntimeError("TargetTracker: call initialize() before using the estimate")
        return self._x, self._p

    def _advance(self, op: Callable[[Array, Array], KernelResult]) -> None:
        """Run one predict or update, repair its result if needed and accept it."""
        x0, p0 = self._state()
        repaired = False
        x, p, status = op(x0, p0)
        if status == INPUT_NOT_PD:  # only after set_state() with a bad covariance
            repaired = True
            self._p = p0 = self._repaired(p0)
            x, p, status = op(x0, p0)
            if status == INPUT_NOT_PD:  # cannot happen after a repair; keep the state
                x, p, status = x0, p0, OK
        if status == OUTPUT_NOT_FINITE:
            repaired = True
            if np.all(np.isfinite(x)):
                p = self._repaired(p)
            else:
                assert self._good_x is not None  # set with the state
                x, p = self._good_x.copy(), self._fallback_cov()
        elif status == OUTPUT_NOT_PD:
            repaired = True
            p = self._repaired(p)
        # kernels return new arrays and nothing here writes into them: no copies needed
        self._x, self._p = x, p
        self._good_x, self._good_p = x, p
        if repaired:
            self.repairs += 1
            self.last_step_repaired = True

    def _repaired(self, p: Array) -> Array:
        """A positive definite covariance close to ``p``, or the inflated last good one."""
        fixed = repair_covariance(p)
        if fixed is not None and has_sigma_points(fixed, self._lam):
            return fixed
        return self._fallback_cov()

    def _fallback_cov(self) -> Array:
        assert self._good_p is not None  # set with the state
        p: Array = FALLBACK_INFLATION * self._good_p
        if has_sigma_points(p, self._lam):
            return p
        return self._default_cov()

    def _default_cov(self) -> Array:
        """Diagonal covariance from the prior standard deviations (last resort)."""
        c = self.config
        return np.diag(
            [
                c.prior_range_std_m**2,
                c.prior_speed_std_mps**2,
                c.prior_range_std_m**2,
                c.prior_speed_std_mps**2,
                c.prior_f0_std_hz**2,
            ]
        )

    @staticmethod
    def _finite_measurement(bearing: float, frequency: float) -> tuple[float, float]:
        b, f = float(bearing), float(frequency)
        if not (math.isfinite(b) and math.isfinite(f)):
            raise ValueError(f"measurement must be finite, got bearing={b!r}, frequency={f!r}")
        return b, f

    @staticmethod
    def _carrier_state(carrier_xy: Sequence[float], carrier_vxy: Sequence[float]) -> Array:
        """(x, y, vx, vy) of the carrier as a float array of shape (4,), checked finite."""
        if len(carrier_xy) != 2 or len(carrier_vxy) != 2:
            raise ValueError(
                f"carrier_xy, carrier_vxy: expected 2 numbers each, got {carrier_xy!r}, "
                f"{carrier_vxy!r}"
            )
        c = np.array([*carrier_xy, *carrier_vxy], dtype=float)
        if not math.isfinite(c[0] + c[1] + c[2] + c[3]):
            raise ValueError(f"carrier state must be finite, got {c!r}")
        return c

    @staticmethod
    def _finite_vector(value: Sequence[float], size: int, name: str) -> Array:
        v = np.array(value, dtype=float).reshape(-1)
        if v.shape != (size,) or not np.all(np.isfinite(v)):
            raise ValueError(f"{name}: expected {size} finite numbers, got {value!r}")
        return v
