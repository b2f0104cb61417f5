"""One target's TMA as an object: :class:`TargetTracker`, a filter bank of one filter.

The envs' filter (:class:`bot_env.tma.bank.FilterBank`) with a scalar interface, for tracking
one target by hand (a notebook, the filter's benchmark, the tests).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from bot_env.tma.bank import FilterBank
from bot_env.tma.config import TMAConfig
from bot_env.tma.model import STATE_DIM
from bot_env.tma.priors import TargetLaw
from bot_env.validation import as_float, as_int

Array = np.ndarray


class TargetTracker:
    """Onboard TMA of one target: a UKF on (x, vx, y, vy, f0) from bearings and frequencies.

    Parameters
    ----------
    config, dt : TMAConfig (defaults if None), float
        The filter's settings and the time step of :meth:`predict` (s).
    sigma_eps : float, optional
        The target's acceleration noise (m/s^2), used when ``config.sigma_eps`` is None.
    law : TargetLaw, optional
        The target's initial law (the mission brief); required by ``"auto"`` priors.

    Attributes
    ----------
    config, dt, law, bank : TMAConfig, float, TargetLaw or None, FilterBank
        The parameters (the config with its defaults) and the filter (one row).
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
        self.law = law
        self.bank = FilterBank(self.config, self.dt, [sigma_eps], 1, [law])

    @property
    def initialized(self) -> bool:
        """False until :meth:`initialize` (or :meth:`set_state`) has been called."""
        return bool(self.bank.initialized[0, 0])

    @property
    def mean(self) -> Array:
        """State estimate (x, vx, y, vy, f0), shape (5,), in m, m/s, Hz (a copy)."""
        self._require_state()
        return self.bank.mean[0, 0].copy()

    @property
    def cov(self) -> Array:
        """State covariance, shape (5, 5) (a copy)."""
        self._require_state()
        return self.bank.cov[0, 0].copy()

    @property
    def repairs(self) -> int:
        """Predicts and updates whose result had to be repaired since construction."""
        return int(self.bank.repairs[0, 0])

    @property
    def reinitializations(self) -> int:
        """Times the divergence test restarted the track since construction."""
        return int(self.bank.reinitializations[0, 0])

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
        carrier_xy, carrier_vxy : array_like, shape (2,) (the velocity optional)
            Carrier position (m) and velocity (m/s) at the measurement; with the velocity, the
            measurement joins the re-initialisation window.
        bearing, frequency : float
            Measured bearing (rad, clockwise from north) and frequency (Hz).
        step : int
            Time steps since the target law's time 0 (where ``"auto"`` priors take the law).
        """
        cxy = _finite_vector(carrier_xy, 2, "carrier_xy")
        b, f = _finite_measurement(bearing, frequency)
        k = as_int(step, "step", ge=0)
        cv = None if carrier_vxy is None else _carrier_state(cxy.tolist(), carrier_vxy)[None, 2:]
        self.bank.initialize([0], cxy[None], np.array([b]), np.array([f]), np.array([k]), cv)

    def set_state(self, mean: Sequence[float], cov: Array) -> None:
        """Overwrite the estimate (for checkpoints and tests).

        Parameters
        ----------
        mean, cov : array_like, shapes (5,), (5, 5)
            Finite state and covariance (one without sigma points is repaired by the next
            predict or update).
        """
        x = _finite_vector(mean, STATE_DIM, "mean")
        p = np.array(cov, dtype=float)
        if p.shape != (STATE_DIM, STATE_DIM) or not np.all(np.isfinite(p)):
            raise ValueError(f"cov: expected a finite (5, 5) array, got {cov!r}")
        self.bank.set_state([0], x[None], p[None])

    def predict(self) -> None:
        """Advance the estimate by ``dt`` (NCV kinematics, f0 random walk)."""
        self._require_state()
        self.bank.predict([0])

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
        bearing, frequency : float
            Measured bearing (rad, clockwise from north) and received frequency (Hz).
        carrier_xy, carrier_vxy : array_like, shape (2,)
            Carrier position (m) and velocity (m/s) at the measurement time.
        """
        self._require_state()
        z = np.array(_finite_measurement(bearing, frequency))
        carrier = _carrier_state(carrier_xy, carrier_vxy)
        self.bank.update([0], z[None], carrier[None])

    def step(
        self,
        measurement: tuple[float, float] | None,
        carrier_xy: Sequence[float],
        carrier_vxy: Sequence[float],
    ) -> None:
        """One time step: :meth:`predict`, then :meth:`update` if there is a measurement.

        Before the track exists, the first measurement initialises it (no predict).

        Parameters
        ----------
        measurement : (bearing rad, frequency Hz) or None
            The measurement at the end of the step, if the target was detected.
        carrier_xy, carrier_vxy : array_like, shape (2,)
            Carrier position (m) and velocity (m/s) at the end of the step.
        """
        if not self.initialized:
            if measurement is not None:
                self.initialize(carrier_xy, *measurement, int(self.bank.step_index[0]), carrier_vxy)
            else:  # a step passes before the track exists
                self.bank.step_index[0] += 1
            return
        self.predict()
        if measurement is not None:
            self.update(measurement[0], measurement[1], carrier_xy, carrier_vxy)

    def _require_state(self) -> None:
        if not self.initialized:
            raise RuntimeError("TargetTracker: call initialize() before using the estimate")


def _finite_measurement(bearing: float, frequency: float) -> tuple[float, float]:
    b, f = float(bearing), float(frequency)
    if not (math.isfinite(b) and math.isfinite(f)):
        raise ValueError(f"measurement must be finite, got bearing={b!r}, frequency={f!r}")
    return b, f


def _carrier_state(carrier_xy: Sequence[float], carrier_vxy: Sequence[float]) -> Array:
    """(x, y, vx, vy) of the carrier (4,), checked finite."""
    if len(carrier_xy) != 2 or len(carrier_vxy) != 2:
        raise ValueError(
            f"carrier_xy, carrier_vxy: expected 2 numbers each, got {carrier_xy!r}, {carrier_vxy!r}"
        )
    c = np.array([*carrier_xy, *carrier_vxy], dtype=float)
    if not math.isfinite(c[0] + c[1] + c[2] + c[3]):
        raise ValueError(f"carrier state must be finite, got {c!r}")
    return c


def _finite_vector(value: Sequence[float], size: int, name: str) -> Array:
    v = np.array(value, dtype=float).reshape(-1)
    if v.shape != (size,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{name}: expected {size} finite numbers, got {value!r}")
    return v


__all__ = ["TargetTracker"]
