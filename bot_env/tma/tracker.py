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

Prior: the first bearing and a range ``r ~ N(r0, sr^2)`` through the exact moments of the
polar-to-Cartesian transform (:func:`polar_position_moments`); with ``prior_range_m: auto``
(scenarios 3-4) ``r0`` and ``sr`` come from the target's initial law as the carrier sees it
when the track starts (:func:`range_prior`); with ``prior_velocity: auto`` the velocity's mean
and covariance are that law's at that time (:func:`velocity_prior`), else 0 +-
``prior_speed_std_mps``.

Divergence: a sliding-window test of the normalised innovations squared restarts a track
whose estimate no longer explains the measurements (a close pass can throw the UKF tens of
kilometres off while its covariance stays small) from a fit of its latest measurements
(:mod:`bot_env.tma.recovery`); see :class:`TargetTracker`.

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
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter, unscented_transform
from numpy.linalg import LinAlgError
from scipy.linalg import block_diag, cholesky

from bot_env.models.geometry import wrap_angle
from bot_env.models.sensor import measurement_function
from bot_env.models.targets import NCVTargetModel
from bot_env.tma.config import AUTO, TMAConfig
from bot_env.validation import ConfigError, as_float, as_int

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


@dataclass(frozen=True)
class TargetLaw:
    """What the mission brief says of one target: the law of its state at time 0.

    Attributes
    ----------
    mean : np.ndarray, shape (4,)
        Mean of (x, vx, y, vy) at the env's time 0 (m, m/s): the scenario's ``initial_mean``.
    cov : np.ndarray, shape (4, 4)
        Its covariance (m^2, m^2/s^2): the scenario's ``initial_cov`` (or ``initial_std``^2).
    model : NCVTargetModel
        The target's motion model (its time step is the env's), which carries the law forward.
    name : str
        The target's name, for error messages.
    """

    mean: Array
    cov: Array
    model: NCVTargetModel
    name: str = "target"

    @classmethod
    def from_target(cls, target: Any) -> TargetLaw:
        """The law of a scenario target (:class:`bot_env.scenario.TargetConfig`)."""
        return cls(
            mean=np.asarray(target.initial_mean, dtype=float),
            cov=np.asarray(target.initial_cov, dtype=float),
            model=target.model,
            name=str(target.name),
        )

    def position_at(self, step: int) -> tuple[Array, Array]:
        """Mean (2,) and covariance (2, 2) of the position (x, y) after ``step`` steps (m, m^2).

        The exact moments of the NCV law (:meth:`NCVTargetModel.moments`).
        """
        mean, cov = self.model.moments(self.mean, self.cov, int(step))
        return mean[[0, 2]], cov[np.ix_([0, 2], [0, 2])]

    def velocity_at(self, step: int) -> tuple[Array, Array]:
        """Mean (2,) and covariance (2, 2) of the velocity (vx, vy) after ``step`` steps.

        In m/s and m^2/s^2: the exact moments of the NCV law (:meth:`NCVTargetModel.moments`),
        the initial velocity covariance plus the accumulated acceleration noise.
        """
        mean, cov = self.model.moments(self.mean, self.cov, int(step))
        return mean[[1, 3]], cov[np.ix_([1, 3], [1, 3])]


def check_law(config: TMAConfig, law: TargetLaw | None) -> None:
    """Raise ConfigError when ``config`` asks for ``"auto"`` and ``law`` cannot provide it.

    ``prior_range_m: auto`` needs a law (and ``prior_range_std_m: auto`` a position spread in
    every direction); ``prior_velocity: auto`` needs a law whose velocity covariance is
    positive definite.
    """
    if not (config.auto_range or config.auto_velocity):
        return
    if law is None:
        if config.auto_range:
            raise ConfigError(
                "tma.prior_range_m: got 'auto' but the tracker has no target law; allowed: a "
                "tracker built with law=TargetLaw.from_target(...) (the env does), or a "
                "number (m)"
            )
        raise ConfigError(
            "tma.prior_velocity: got 'auto' but the tracker has no target law; allowed: a "
            "tracker built with law=TargetLaw.from_target(...) (the env does), or 'zero' "
            "(0 +- prior_speed_std_mps)"
        )
    vel_cov = law.cov[np.ix_([1, 3], [1, 3])]
    if config.auto_velocity and not np.linalg.eigvalsh(vel_cov).min() > 0.0:
        raise ConfigError(
            f"tma.prior_velocity: got 'auto' but target {law.name}'s initial law has no "
            f"velocity spread in some direction (velocity covariance {vel_cov.tolist()} "
            "m^2/s^2); allowed: initial_std > 0 in vx and vy, or 'zero' (0 +- "
            "prior_speed_std_mps)"
        )
    if not config.auto_range:
        return
    pos_cov = law.cov[np.ix_([0, 2], [0, 2])]
    if config.prior_range_std_m == AUTO and not np.linalg.eigvalsh(pos_cov).min() > 0.0:
        raise ConfigError(
            f"tma.prior_range_std_m: got 'auto' but target {law.name}'s initial law has no "
            f"spread in some direction (position covariance {pos_cov.tolist()} m^2); allowed: "
            "initial_std > 0 in x and y, or a number (m)"
        )


def range_prior(
    config: TMAConfig, law: TargetLaw | None, step: int, carrier_xy: Array
) -> tuple[float, float]:
    """Prior range r0 (m) and its standard deviation (m) for a track starting at ``step``.

    With numbers in the config, those. With ``prior_range_m: auto``, the law is carried to
    ``step`` (:meth:`TargetLaw.position_at`: mean ``m``, covariance ``S``) and seen from the
    carrier: ``r0 = |m - c|``; with ``prior_range_std_m: auto`` the spread is
    ``sqrt(u^T S u)``, ``u = (m - c) / r0``: the range of the law to first order (the
    second-order bias, ``u_perp^T S u_perp / (2 r0)``, is 30 m at 16 km with a 1 km law, and
    is left out). Should the law's mean be exactly at the carrier, ``r0 = 0`` and the spread
    is ``sqrt(trace(S) / 2)`` (no direction to project on).

    Parameters
    ----------
    config : TMAConfig
    law : TargetLaw or None
        Required with ``"auto"`` (:func:`check_law`).
    step : int
        Time steps since the law's time 0.
    carrier_xy : np.ndarray, shape (2,)
        Carrier position (m) when the track starts.
    """
    if not config.auto_range:
        return float(config.prior_range_m), float(config.prior_range_std_m)
    check_law(config, law)
    assert law is not None
    mean, cov = law.position_at(step)
    d = mean - np.asarray(carrier_xy, dtype=float)
    r0 = math.hypot(float(d[0]), float(d[1]))
    if config.prior_range_std_m != AUTO:
        return r0, float(config.prior_range_std_m)
    if not r0 > 0.0:
        # division guard: the law's mean is exactly at the carrier (u = d / r0 undefined);
        # the law's mean spread over directions, sqrt(trace(S) / 2), instead of raising
        # mid-episode. The prior is then centred on the carrier (polar moments at r0 = 0)
        return 0.0, math.sqrt(0.5 * float(np.trace(cov)))
    u = d / r0
    return r0, math.sqrt(float(u @ cov @ u))


def velocity_prior(config: TMAConfig, law: TargetLaw | None, step: int) -> tuple[Array, Array]:
    """Prior mean (2,) and covariance (2, 2) of the velocity (vx, vy) of a track at ``step``.

    ``prior_velocity: zero``: 0 and ``prior_speed_std_mps^2`` on the diagonal (m/s, m^2/s^2).
    ``prior_velocity: auto``: the target law carried to ``step`` (:meth:`TargetLaw.velocity_at`);
    its position-velocity cross-covariance is left out (see ``TMAConfig.prior_velocity``).

    Parameters
    ----------
    config : TMAConfig
    law : TargetLaw or None
        Required with ``"auto"`` (:func:`check_law`).
    step : int
        Time steps since the law's time 0.
    """
    if not config.auto_velocity:
        try:
            var = config.prior_speed_std_mps**2
        except OverflowError:  # a Python float squared past 1.8e308: initial_state refuses it
            var = math.inf
        return np.zeros(2), np.array([[var, 0.0], [0.0, var]])
    check_law(config, law)
    assert law is not None
    return law.velocity_at(step)


def polar_position_moments(
    carrier_xy: Array, bearing_rad: float, bearing_std_rad: float, r0: float, range_std: float
) -> tuple[Array, Array]:
    """Mean (2,) and covariance (2, 2) of ``c + r (sin b, cos b)``, r and b independent normals.

    ``r ~ N(r0, sr^2)`` and ``b ~ N(b0, sb^2)``. With ``u`` the unit vector along ``b0`` and
    ``w`` across it, ``b = b0 + d``: ``E cos d = l``, ``E sin d = 0``,
    ``E cos^2 d = (1 + l^4) / 2``, ``E sin^2 d = (1 - l^4) / 2``, ``E sin d cos d = 0`` with
    ``l = exp(-sb^2 / 2)``, and ``E r^2 = r0^2 + sr^2``. Hence, exactly:

    * mean ``c + l r0 u``;
    * along the bearing ``(r0^2 + sr^2) (1 + l^4) / 2 - l^2 r0^2`` (to first order ``sr^2``);
    * across it ``(r0^2 + sr^2) (1 - l^4) / 2`` (to first order ``(r0^2 + sr^2) sb^2``: the
      range spread widens the cross-bearing spread, ``r0 sb`` alone ignores it);
    * no along-across covariance.

    Parameters
    ----------
    carrier_xy : np.ndarray, shape (2,)
        c (m).
    bearing_rad, bearing_std_rad : float
        b0 and sb (rad, clockwise from north).
    r0, range_std : float
        r0 and sr (m).
    """
    along = np.array([math.sin(bearing_rad), math.cos(bearing_rad)])
    across = np.array([along[1], -along[0]])
    lam = math.exp(-0.5 * bearing_std_rad**2)
    second = r0**2 + range_std**2
    var_along = 0.5 * second * (1.0 + lam**4) - (lam * r0) ** 2
    var_across = 0.5 * second * (1.0 - lam**4)
    mean = np.asarray(carrier_xy, dtype=float) + lam * r0 * along
    cov = var_along * np.outer(along, along) + var_across * np.outer(across, across)
    return mean, cov


def initial_state(
    config: TMAConfig,
    carrier_xy: Array,
    bearing_rad: float,
    frequency_hz: float,
    range_m: float | None = None,
    range_std_m: float | None = None,
    velocity: tuple[Array, Array] | None = None,
) -> tuple[Array, Array]:
    """Prior mean (5,) and covariance (5, 5) from a first bearing and frequency.

    The position is the polar-to-Cartesian transform of a range ``r ~ N(r0, sr^2)`` and the
    bearing ``b ~ N(bearing, bearing_std^2)`` (:func:`polar_position_moments`, exact first two
    moments); the velocity is :func:`velocity_prior`'s (0 with ``prior_speed_std_mps`` on each
    component, or the target law's), uncorrelated with the position; ``f0`` is the measured
    frequency with ``prior_f0_std_hz``.

    Parameters
    ----------
    config : TMAConfig
    carrier_xy : np.ndarray, shape (2,)
        Carrier position (m).
    bearing_rad, frequency_hz : float
        The first measurement (rad clockwise from north, Hz).
    range_m, range_std_m : float, optional
        r0 and sr (m): by default the config's numbers (:func:`range_prior` resolves
        ``"auto"``; with ``"auto"`` they must be given).
    velocity : (np.ndarray (2,), np.ndarray (2, 2)), optional
        Velocity mean (m/s) and covariance (m^2/s^2): by default 0 +- ``prior_speed_std_mps``
        (:func:`velocity_prior` resolves ``prior_velocity: auto``; with it they must be given).
    """
    if velocity is None:
        if config.auto_velocity:
            raise ConfigError(
                "initial_state: tma.prior_velocity is 'auto'; allowed: pass velocity (from "
                "velocity_prior)"
            )
        velocity = velocity_prior(config, None, 0)
    if range_m is None or range_std_m is None:
        if config.auto_range or config.prior_range_std_m == AUTO:
            raise ConfigError(
                "initial_state: tma.prior_range_m is 'auto'; allowed: pass range_m and "
                "range_std_m (from range_prior)"
            )
        range_m, range_std_m = float(config.prior_range_m), float(config.prior_range_std_m)
    try:
        pos, pos_cov = polar_position_moments(
            carrier_xy, bearing_rad, math.radians(config.bearing_std_deg), range_m, range_std_m
        )
        v_mean, v_cov = velocity
        x = np.array([pos[0], float(v_mean[0]), pos[1], float(v_mean[1]), float(frequency_hz)])
        p = np.zeros((STATE_DIM, STATE_DIM))
        p[np.ix_([0, 2], [0, 2])] = pos_cov
        p[np.ix_([1, 3], [1, 3])] = v_cov
        p[4, 4] = config.prior_f0_std_hz**2
        finite = bool(np.all(np.isfinite(x)) and np.all(np.isfinite(p)))
    except OverflowError:  # a Python float squared past 1.8e308
        finite = False
    if not finite:  # overflow guard: one line naming the settings, not a numpy traceback
        raise ConfigError(
            f"tma: the prior (range {range_m:g} m, range std {range_std_m:g} m, velocity "
            f"{np.asarray(velocity[0]).tolist()} m/s with covariance "
            f"{np.asarray(velocity[1]).tolist()} m^2/s^2, f0 std {config.prior_f0_std_hz:g} Hz) "
            "overflows; allowed: tma.prior_range_m, prior_range_std_m, prior_speed_std_mps "
            "and prior_f0_std_hz whose squares are finite (see docs/validation.md)"
        )
    return x, p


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
    """Division guard: raise ConfigError when ``alpha^2 (n + kappa)`` is below the floor.

    filterpy's ``MerweScaledSigmaPoints`` divides by it; ``alpha = 1e-200`` makes it 0.
    """
    spread = config.alpha**2 * (n + config.kappa)
    if not spread >= MIN_SIGMA_SPREAD:
        raise ConfigError(
            f"tma.alpha, tma.kappa: got alpha {config.alpha:g}, kappa {config.kappa:g} "
            f"(alpha^2 ({n} + kappa) = {spread:.3g}); allowed: alpha^2 ({n} + kappa) >= "
            f"{MIN_SIGMA_SPREAD:g} (the UKF's sigma-point weights divide by it)"
        )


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
        #: NIS of the last update (NaN when it was not computed)
        self.last_nis = math.nan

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
        self.last_nis = math.nan
        try:
            ukf.sigmas_f = ukf.points_fn.sigma_points(ukf.x, ukf.P)
        except LinAlgError:
            return x, p, INPUT_NOT_PD
        try:
            ukf.update(z, carrier_xy=carrier[:2], carrier_vxy=carrier[2:])
        except LinAlgError:  # singular innovation covariance
            return x, p, OUTPUT_NOT_FINITE
        y0, y1, si = float(ukf.y[0]), float(ukf.y[1]), ukf.SI
        # numba_kernel.nis_of's expression, in its order
        self.last_nis = float(
            y0 * (si[0, 0] * y0 + si[0, 1] * y1) + y1 * (si[1, 0] * y0 + si[1, 1] * y1)
        )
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
        #: NIS of the last update (NaN when it was not computed)
        self.last_nis = math.nan

    def predict(self, x: Array, p: Array) -> KernelResult:
        from bot_env.tma import numba_kernel  # imports numba; compiles on first use

        return numba_kernel.ukf_predict(x, p, self.transition, self.q, self.wm, self.wc, self.lam)

    def update(self, x: Array, p: Array, z: Array, carrier: Array) -> KernelResult:
        from bot_env.tma import numba_kernel

        self.last_nis = math.nan
        try:
            xo, po, status, nis = numba_kernel.ukf_update_nis(
                x, p, z, self.r, carrier, self.sound_speed, self.wm, self.wc, self.lam
            )
        except LinAlgError:  # singular innovation covariance
            return x, p, OUTPUT_NOT_FINITE
        self.last_nis = float(nis)
        return xo, po, status


class _Kernel(Protocol):
    last_nis: float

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
    law : TargetLaw, optional
        The target's initial law (the mission brief); required when ``config.prior_range_m``
        or ``config.prior_velocity`` is ``"auto"`` (ConfigError otherwise).

    Attributes
    ----------
    config : TMAConfig
    dt : float
    repairs : int
        Number of predicts and updates whose result had to be repaired since construction.
    last_step_repaired : bool
        True when the last step (a :meth:`predict` and the updates after it) was repaired.
    reinitializations : int
        Number of times the divergence test restarted the track since construction.
    last_step_reinitialized : bool
        True when the last step's update restarted the track.
    last_nis : float
        Normalised innovation squared of the last update (NaN before the first).
    step_index : int
        Time steps since the target law's time 0 (the env's time index).

    Notes
    -----
    With ``kernel="numba"`` the first predict and update compile the kernel (a few seconds,
    once per process).

    Divergence. After each update the NIS ``y^T S^-1 y`` of its innovation joins a window of
    the last ``nis_window`` W updates; once W updates have been made since the track
    (re)started, a window sum above ``chi2.ppf(1 - nis_false_alarm, 2 W)`` declares the track
    diverged: it is restarted from a fit of the last ``reinit_window`` measurements
    (:func:`bot_env.tma.recovery.fit_window`), or, if that fit fails, from the prior of
    :func:`initial_state` at the latest bearing. Covariance repairs and re-initialisations
    are counted apart (:attr:`repairs`, :attr:`reinitializations`).
    """

    def __init__(
        self,
        config: TMAConfig | None = None,
        dt: float = 60.0,
        sigma_eps: float | None = None,
        law: TargetLaw | None = None,
    ) -> None:
        self.config = TMAConfig() if config is None else config
        self.dt = as_float(dt, "tma.dt", gt=0, unit="s")
        check_law(self.config, law)
        self.law = law
        if sigma_eps is not None:
            sigma_eps = as_float(sigma_eps, "sigma_eps", ge=0, unit="m/s^2")
        transition, q = process_model(self.config, self.dt, sigma_eps)
        #: process noise of the filter's motion model (m/s^2): the config's, else the target's
        self.sigma_eps = filter_process_noise(self.config, sigma_eps)
        self._r = measurement_covariance(self.config)
        self._lam = sigma_lambda(self.config)
        check_sigma_spread(self.config)
        self._kernel = _KERNELS[self.config.kernel](self.config, self.dt, transition, q, self._r)
        self._x: Array | None = None
        self._p: Array | None = None
        self._good_x: Array | None = None
        self._good_p: Array | None = None
        self.repairs = 0
        self.last_step_repaired = False
        #: time steps since the law's time 0 (the env's time index), counted by predict()
        self.step_index = 0
        #: range spread (m) of the track's prior (the last resort covariance's scale)
        self._prior_range_std = 0.0
        self.reinitializations = 0
        self.last_step_reinitialized = False
        self.last_nis = math.nan
        #: threshold of the window sum of NIS (inf when the test is off)
        self.nis_threshold = nis_threshold(self.config)
        # the divergence test's window (oldest first) and the measurements a re-init fits
        w, b = self.config.nis_window, self.config.reinit_window
        self._nis = np.zeros(w)
        self._n_nis = 0
        self._buf_z = np.zeros((b, MEAS_DIM))
        self._buf_c = np.zeros((b, 4))
        self._buf_k = np.zeros(b, dtype=np.int64)
        self._n_buf = 0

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

    def initialize(
        self,
        carrier_xy: Sequence[float],
        bearing: float,
        frequency: float,
        step: int = 0,
        carrier_vxy: Sequence[float] | None = None,
    ) -> None:
        """Start the track from a first bearing (rad) and frequency (Hz).

        Parameters
        ----------
        carrier_xy : array_like, shape (2,)
            Carrier position (m) at the time of the measurement.
        bearing : float
            Measured bearing (rad, clockwise from north).
        frequency : float
            Measured frequency (Hz); the prior mean of f0.
        step : int
            Time steps since the target law's time 0 (the env's time index): where
            ``prior_range_m: auto`` and ``prior_velocity: auto`` take the law
            (:func:`range_prior`, :func:`velocity_prior`).
        carrier_vxy : array_like, shape (2,), optional
            Carrier velocity (m/s); with it the measurement also joins the window that a
            re-initialisation fits.
        """
        cxy = self._finite_vector(carrier_xy, 2, "carrier_xy")
        b, f = self._finite_measurement(bearing, frequency)
        self.step_index = as_int(step, "step", ge=0)
        r0, sr = range_prior(self.config, self.law, self.step_index, cxy)
        v = velocity_prior(self.config, self.law, self.step_index)
        x, p = initial_state(self.config, cxy, b, f, r0, sr, v)
        self._prior_range_std = sr
        self._x, self._p = x, p
        self._good_x, self._good_p = x.copy(), p.copy()
        self.last_step_repaired = False
        self.last_step_reinitialized = False
        self._n_nis = 0
        self._n_buf = 0
        if carrier_vxy is not None:
            self._remember(np.array([b, f]), self._carrier_state(cxy.tolist(), carrier_vxy))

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
        self._n_nis = 0  # the divergence test restarts with the new estimate
        if has_sigma_points(0.5 * (p + p.T), self._lam):
            self._good_x, self._good_p = x.copy(), 0.5 * (p + p.T)
        elif self._good_x is None:
            self._good_x, self._good_p = x.copy(), self._default_cov()

    # ---- filtering ----------------------------------------------------------------------

    def predict(self) -> None:
        """Advance the estimate by ``dt`` (NCV kinematics, f0 random walk)."""
        self._state()
        self.last_step_repaired = False
        self.last_step_reinitialized = False
        self.step_index += 1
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
        self.last_nis = float(self._kernel.last_nis)
        self._remember(z, carrier)
        if self.test_divergence(self.last_nis):
            self.reinitialize()

    def test_divergence(self, nis: float) -> bool:
        """Add an update's NIS to the window; True when the window sum exceeds the threshold.

        A non-finite NIS (an update that could not compute it) is left out; the test is off
        (always False) with ``nis_window: 0``, and waits for W updates after a (re)start.
        """
        w = self.config.nis_window
        if w == 0 or not math.isfinite(nis):
            return False
        self._nis[:-1] = self._nis[1:]
        self._nis[-1] = nis
        self._n_nis += 1
        if self._n_nis < w:
            return False
        total = 0.0
        for value in self._nis.tolist():  # oldest first (the batched tracker's order)
            total += value
        return total > self.nis_threshold

    def reinitialize(self) -> None:
        """Restart the track from its latest measurements (see the class notes)."""
        from bot_env.tma.recovery import fit_window

        n = self._n_buf
        if n == 0:  # no measurement to restart from (cannot happen after an update)
            return
        z, c, k = self._buf_z[-n:], self._buf_c[-n:], self._buf_k[-n:]
        r0, sr = range_prior(self.config, self.law, self.step_index, c[-1, :2])
        v = velocity_prior(self.config, self.law, self.step_index)
        fit = fit_window(
            self.config,
            self.dt,
            z,
            c,
            k,
            (r0, sr),
            guess=self._x,
            velocity_prior=v if self.config.auto_velocity else None,
        )
        if fit is not None and has_sigma_points(fit.cov, self._lam):
            x, p = fit.mean, fit.cov
        else:  # the prior at the latest bearing
            x, p = initial_state(self.config, c[-1, :2], z[-1, 0], z[-1, 1], r0, sr, v)
        self._prior_range_std = sr
        self._x, self._p = x, p
        self._good_x, self._good_p = x.copy(), p.copy()
        self._n_nis = 0
        self.reinitializations += 1
        self.last_step_reinitialized = True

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
                self.initialize(carrier_xy, *measurement, self.step_index, carrier_vxy)
            else:  # a step passes before the track exists
                self.step_index += 1
            return
        self.predict()
        if measurement is not None:
            self.update(measurement[0], measurement[1], carrier_xy, carrier_vxy)

    # ---- internals ----------------------------------------------------------------------

    def _remember(self, z: Array, carrier: Array) -> None:
        """Push a measurement (2,) and the carrier (4,) into the re-initialisation window."""
        self._buf_z[:-1] = self._buf_z[1:]
        self._buf_c[:-1] = self._buf_c[1:]
        self._buf_k[:-1] = self._buf_k[1:]
        self._buf_z[-1], self._buf_c[-1], self._buf_k[-1] = z, carrier, self.step_index
        self._n_buf = min(self._n_buf + 1, self._buf_k.size)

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
        if c.prior_range_std_m != AUTO:
            sr = float(c.prior_range_std_m)
        elif self._prior_range_std > 0.0:  # the track's own prior
            sr = self._prior_range_std
        else:  # a set_state() track that never had one: the law's widest position spread
            assert self.law is not None  # check_law
            sr = math.sqrt(float(np.linalg.eigvalsh(self.law.position_at(self.step_index)[1])[-1]))
        if c.auto_velocity:  # the law's velocity variances now
            vx2, vy2 = np.diag(velocity_prior(c, self.law, self.step_index)[1]).tolist()
        else:
            vx2 = vy2 = c.prior_speed_std_mps**2
        return np.diag([sr**2, vx2, sr**2, vy2, c.prior_f0_std_hz**2])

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
