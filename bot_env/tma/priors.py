"""The prior of a new track: what the mission brief and a first bearing say of the target.

:func:`initial_state` builds it from the range and velocity priors (:func:`range_prior`,
:func:`velocity_prior`: the config's numbers, or the target's initial law, :class:`TargetLaw`,
with ``"auto"``); docs/benchmarks.md derives the choices.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from bot_env.models.targets import NCVTargetModel
from bot_env.tma.config import AUTO, TMAConfig
from bot_env.tma.model import STATE_DIM
from bot_env.validation import ConfigError

Array = np.ndarray


@dataclass(frozen=True)
class TargetLaw:
    """What the mission brief says of one target: the law of its state at time 0.

    Attributes
    ----------
    mean, cov : np.ndarray, shapes (4,), (4, 4)
        Mean of (x, vx, y, vy) at the env's time 0 (m, m/s) and its covariance (m^2, m^2/s^2):
        the scenario's ``initial_mean`` and ``initial_cov`` (or ``initial_std``^2).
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

    def moments_at(self, step: int) -> tuple[Array, Array]:
        """Mean (4,) and covariance (4, 4) of the state after ``step`` steps (read-only; cached)."""
        cache: dict[int, tuple[Array, Array]] = self.__dict__.setdefault("_moments", {})
        step = int(step)
        if step not in cache:
            mean, cov = self.model.moments(self.mean, self.cov, step)
            mean.setflags(write=False)
            cov.setflags(write=False)
            cache[step] = (mean, cov)
        return cache[step]

    def position_at(self, step: int) -> tuple[Array, Array]:
        """Mean (2,) and covariance (2, 2) of the position (x, y) after ``step`` steps (m, m^2)."""
        mean, cov = self.moments_at(step)
        return mean[[0, 2]], cov[np.ix_([0, 2], [0, 2])]

    def velocity_at(self, step: int) -> tuple[Array, Array]:
        """Mean (2,) and covariance (2, 2) of the velocity after ``step`` steps (m/s, m^2/s^2)."""
        mean, cov = self.moments_at(step)
        return mean[[1, 3]], cov[np.ix_([1, 3], [1, 3])]


def check_law(config: TMAConfig, law: TargetLaw | None) -> None:
    """Raise ConfigError when ``config`` asks for ``"auto"`` and ``law`` cannot provide it.

    ``prior_range_m: auto`` needs a law (and ``prior_range_std_m: auto`` a position spread in
    every direction); ``prior_velocity: auto`` needs a law whose velocity covariance is
    positive definite.
    """
    if not (config.auto_range or config.auto_velocity):
        return
    if law is not None and config in law.__dict__.get("_checked", ()):
        return  # checked already (every new track asks)
    if law is None:
        field, other = (
            ("prior_range_m", "a number (m)")
            if config.auto_range
            else ("prior_velocity", "'zero' (0 +- prior_speed_std_mps)")
        )
        raise ConfigError(
            f"tma.{field}: got 'auto' but the tracker has no target law; allowed: a tracker "
            f"built with law=TargetLaw.from_target(...) (the env does), or {other}"
        )
    vel_cov = law.cov[np.ix_([1, 3], [1, 3])]
    if config.auto_velocity and not np.linalg.eigvalsh(vel_cov).min() > 0.0:
        raise ConfigError(
            f"tma.prior_velocity: got 'auto' but target {law.name}'s initial law has no "
            f"velocity spread in some direction (velocity covariance {vel_cov.tolist()} "
            "m^2/s^2); allowed: initial_std > 0 in vx and vy, or 'zero' (0 +- "
            "prior_speed_std_mps)"
        )
    pos_cov = law.cov[np.ix_([0, 2], [0, 2])]
    if config.prior_range_std_m == AUTO and not np.linalg.eigvalsh(pos_cov).min() > 0.0:
        raise ConfigError(
            f"tma.prior_range_std_m: got 'auto' but target {law.name}'s initial law has no "
            f"spread in some direction (position covariance {pos_cov.tolist()} m^2); allowed: "
            "initial_std > 0 in x and y, or a number (m)"
        )
    law.__dict__.setdefault("_checked", set()).add(config)


def range_prior(
    config: TMAConfig, law: TargetLaw | None, step: int, carrier_xy: Array
) -> tuple[float, float]:
    """Prior range r0 (m) and its standard deviation (m) for a track starting at ``step``.

    With numbers in the config, those. With ``prior_range_m: auto``, the law carried to
    ``step`` (mean ``m``, position covariance ``S``) seen from the carrier: ``r0 = |m - c|``;
    with ``prior_range_std_m: auto`` the spread is ``sqrt(u^T S u)``, ``u = (m - c) / r0`` (the
    range to first order), or ``sqrt(trace(S) / 2)`` should ``m`` be exactly at the carrier.

    Parameters
    ----------
    config, law, step : TMAConfig, TargetLaw or None, int
        The settings; the law (required with ``"auto"``: :func:`check_law`) and the time steps
        since its time 0.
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
    if not r0 > 0.0:  # division guard: u undefined; no raise mid-episode
        return 0.0, math.sqrt(0.5 * float(np.trace(cov)))
    u = d / r0
    return r0, math.sqrt(float(u @ cov @ u))


def velocity_prior(config: TMAConfig, law: TargetLaw | None, step: int) -> tuple[Array, Array]:
    """Prior mean (2,) and covariance (2, 2) of the velocity (vx, vy) of a track at ``step``.

    ``prior_velocity: zero``: 0 and ``prior_speed_std_mps^2`` on the diagonal (m/s, m^2/s^2);
    ``auto``: the target law carried to ``step`` (:meth:`TargetLaw.velocity_at`).

    Parameters
    ----------
    config, law, step
        As for :func:`range_prior`.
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

    ``r ~ N(r0, sr^2)``, ``b ~ N(b0, sb^2)``, ``l = exp(-sb^2 / 2)``, ``u`` the unit vector along
    ``b0`` (derivation: docs/benchmarks.md): mean ``c + l r0 u``, variance along the bearing
    ``(r0^2 + sr^2) (1 + l^4) / 2 - l^2 r0^2``, across it ``(r0^2 + sr^2) (1 - l^4) / 2``, no
    along-across covariance.

    Parameters
    ----------
    carrier_xy, bearing_rad, bearing_std_rad, r0, range_std : np.ndarray (2,), float, ...
        c (m), b0 and sb (rad, clockwise from north), r0 and sr (m).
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


def _given_priors(
    config: TMAConfig,
    range_m: float | None,
    range_std_m: float | None,
    velocity: tuple[Array, Array] | None,
) -> tuple[float, float, tuple[Array, Array]]:
    """:func:`initial_state`'s r0, sr (m) and velocity moments: as given, or the config's."""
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
    return range_m, range_std_m, velocity


def _prior_moments(
    config: TMAConfig,
    carrier_xy: Array,
    bearing_rad: float,
    frequency_hz: float,
    range_m: float,
    range_std_m: float,
    velocity: tuple[Array, Array],
) -> tuple[Array, Array] | None:
    """:func:`initial_state`'s mean (5,) and covariance (5, 5); None if they overflow."""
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
    except OverflowError:  # a Python float squared past 1.8e308
        return None
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(p))):
        return None
    return x, p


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

    The position: :func:`polar_position_moments` of the range and the bearing; the velocity:
    ``velocity`` (:func:`velocity_prior`'s), uncorrelated with it; ``f0``: the measured
    frequency with ``prior_f0_std_hz``.

    Parameters
    ----------
    config, carrier_xy : TMAConfig, np.ndarray (2,)
        The filter's settings; the carrier position (m).
    bearing_rad, frequency_hz : float
        The first measurement (rad clockwise from north, Hz).
    range_m, range_std_m : float, optional
        r0 and sr (m): by default the config's numbers (required with ``"auto"``).
    velocity : (np.ndarray (2,), np.ndarray (2, 2)), optional
        Velocity mean (m/s) and covariance (m^2/s^2): by default 0 +- ``prior_speed_std_mps``
        (required with ``prior_velocity: auto``).
    """
    range_m, range_std_m, velocity = _given_priors(config, range_m, range_std_m, velocity)
    moments = _prior_moments(
        config, carrier_xy, bearing_rad, frequency_hz, range_m, range_std_m, velocity
    )
    if moments is None:  # overflow guard: one line naming the settings, not a numpy traceback
        raise ConfigError(
            f"tma: the prior (range {range_m:g} m, range std {range_std_m:g} m, velocity "
            f"{np.asarray(velocity[0]).tolist()} m/s with covariance "
            f"{np.asarray(velocity[1]).tolist()} m^2/s^2, f0 std {config.prior_f0_std_hz:g} Hz) "
            "overflows; allowed: tma.prior_range_m, prior_range_std_m, prior_speed_std_mps "
            "and prior_f0_std_hz whose squares are finite (see docs/validation.md)"
        )
    return moments


__all__ = [
    "TargetLaw",
    "check_law",
    "initial_state",
    "polar_position_moments",
    "range_prior",
    "velocity_prior",
]
