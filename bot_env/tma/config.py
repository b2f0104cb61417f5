"""Settings of the onboard TMA filter (the carrier's Unscented Kalman filter).

All values have defaults; a YAML ``tma:`` block may override any of them and nothing else.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from bot_env.models.measurement import NOMINAL_SOUND_SPEED
from bot_env.validation import ConfigError, as_choice, as_float, as_int, check_keys, fail

KERNELS = ("numba", "filterpy")
#: the value of ``prior_range_m`` / ``prior_range_std_m`` / ``prior_velocity`` that takes them
#: from the target law
AUTO = "auto"
#: the fields that accept :data:`AUTO` or a number
AUTO_FIELDS = ("prior_range_m", "prior_range_std_m")
#: the value of ``prior_velocity`` for a velocity prior of 0 +- ``prior_speed_std_mps``
ZERO = "zero"
#: the allowed values of ``prior_velocity``
PRIOR_VELOCITIES = (ZERO, AUTO)


@dataclass(frozen=True)
class TMAConfig:
    """Noise levels, prior and sigma-point parameters of the TMA filter.

    Attributes
    ----------
    bearing_std_deg : float
        Standard deviation of a measured bearing (deg). Used for R and for the cross-bearing
        spread of the prior.
    frequency_std_hz : float
        Standard deviation of a measured (received) frequency (Hz).
    sigma_eps : float or None
        Acceleration noise of the filter's NCV motion model (m/s^2). None (the default): the
        target's own ``sigma_eps``; a number overrides it (a mismatched filter, on purpose).
    f0_drift_std_hz : float
        Random-walk standard deviation of the rest frequency f0 per filter step (Hz).
    prior_range_m : float or "auto"
        Range (m) at which the target is placed along the first bearing, or ``"auto"``: the
        range from the carrier, when the track starts, to the mean position of the target's
        initial law (the mission brief, not the draw) carried to that time by its motion model
        (:func:`bot_env.tma.priors.range_prior`; needs the law, which the env passes).
    prior_range_std_m : float or "auto"
        Standard deviation of that range (m), or ``"auto"`` (only with ``prior_range_m:
        auto``): the law's position spread along the line of sight.
    prior_velocity : {"zero", "auto"}
        Prior velocity (vx, vy) of a new track (and of a re-initialisation). ``"zero"`` (the
        default): 0 +- ``prior_speed_std_mps`` per component. ``"auto"``: the target's initial
        law carried to the time the track starts (:meth:`bot_env.tma.priors.TargetLaw.
        velocity_at`), uncorrelated with the position (the law's cross terms next to the first
        bearing's narrow spread can make the covariance indefinite; docs/benchmarks.md). Needs
        a law whose velocity covariance is positive definite.
    prior_speed_std_mps : float
        Standard deviation of each velocity component of the prior (m/s) with
        ``prior_velocity: zero`` (unused with ``"auto"``).
    prior_f0_std_hz : float
        Standard deviation of the prior rest frequency (Hz); its mean is the first measured
        frequency.
    sound_speed : float
        Sound speed c (m/s) of the Doppler model ``f = f0 (1 - rdot / c)``.
    alpha : float
        Spread of the Merwe scaled sigma points (0 < alpha <= 1): ``alpha sqrt(n + kappa)``
        standard deviations from the mean. The default 0.3 keeps them inside the ~0.5
        range-to-range-std ratio of the prior (no sigma point behind the carrier, which would
        flip its bearing) while sampling the nonlinearity; the textbook 1e-3 gives weights of
        order -1e6 (4 covariance repairs in 24,000 steps, 0.3 none, for the same accuracy).
    beta : float
        Prior-distribution parameter of the covariance weights; 2 is optimal for a Gaussian.
    kappa : float
        Secondary scaling parameter. The default 0 (Van der Merwe's choice) keeps ``n + kappa``
        positive for the 5-D state; ``3 - n = -2`` is the other common choice.
    kernel : {"numba", "filterpy"}
        The numba kernel (the default: one call for all filters, :mod:`bot_env.tma.ukf_kernel`)
        or filterpy's ``UnscentedKalmanFilter`` (the reference, filter by filter, slower:
        :mod:`bot_env.tma.ukf_filterpy`). The two agree to rounding.
    nis_window : int
        Divergence test: the number W of latest updates whose normalised innovations squared
        are summed; the track is declared diverged when the sum exceeds the ``1 -
        nis_false_alarm`` quantile of chi-square(2 W), once W updates were made since the
        track (re)started; 0 turns the test off.
    nis_false_alarm : float
        Tail probability of that quantile (dimensionless, 0 < p < 1), i.e. the chance that a
        consistent filter trips the test at one update.
    reinit_window : int
        Number of latest measurements (at least 3) that a re-initialisation fits
        (:mod:`bot_env.tma.recovery`).
    reinit_inflation : float
        Factor (>= 1) by which that fit's covariance discounts the measurements' information.
    """

    bearing_std_deg: float = 1.0
    frequency_std_hz: float = 0.05
    sigma_eps: float | None = None
    f0_drift_std_hz: float = 1e-4
    prior_range_m: float | str = 10_000.0
    prior_range_std_m: float | str = 5_000.0
    prior_velocity: str = ZERO
    prior_speed_std_mps: float = 5.0
    prior_f0_std_hz: float = 2.0
    sound_speed: float = NOMINAL_SOUND_SPEED
    alpha: float = 0.3
    beta: float = 2.0
    kappa: float = 0.0
    kernel: str = "numba"
    nis_window: int = 4
    nis_false_alarm: float = 1e-8
    reinit_window: int = 8
    reinit_inflation: float = 4.0

    def __post_init__(self) -> None:
        _check_combination(_validate(asdict(self), "tma"), "tma")

    @classmethod
    def from_dict(cls, spec: Any, field: str = "tma") -> TMAConfig:
        """Build from a YAML mapping; unknown keys and bad values raise :class:`ConfigError`.

        Parameters
        ----------
        spec : Mapping or None
            The ``tma`` block; ``None`` means all defaults.
        field : str
            Dotted path of the block, used in error messages.
        """
        if spec is None:
            return cls()
        d = _validate(check_keys(spec, field, optional=list(cls.__dataclass_fields__)), field)
        _check_combination({**asdict(cls()), **d}, field)
        return cls(**d)

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form (for metadata and logs)."""
        return asdict(self)

    @property
    def auto_range(self) -> bool:
        """True when the prior range comes from the target's initial law (``"auto"``)."""
        return self.prior_range_m == AUTO

    @property
    def auto_velocity(self) -> bool:
        """True when the prior velocity comes from the target's initial law (``"auto"``)."""
        return self.prior_velocity == AUTO


# keyword bounds and unit passed to as_float for each numeric field
_FLOAT_BOUNDS: dict[str, dict[str, Any]] = {
    "bearing_std_deg": {"gt": 0, "le": 45, "unit": "deg"},
    "frequency_std_hz": {"gt": 0, "unit": "Hz"},
    "sigma_eps": {"ge": 0, "unit": "m/s^2"},
    "f0_drift_std_hz": {"ge": 0, "unit": "Hz per step"},
    "prior_range_m": {"gt": 0, "unit": "m"},
    "prior_range_std_m": {"gt": 0, "unit": "m"},
    "prior_speed_std_mps": {"gt": 0, "unit": "m/s"},
    "prior_f0_std_hz": {"gt": 0, "unit": "Hz"},
    "sound_speed": {"gt": 0, "unit": "m/s"},
    "alpha": {"gt": 0, "le": 1},
    "beta": {"ge": 0},
    "kappa": {"gt": -5},  # n + kappa > 0 for the 5-D state
    "nis_false_alarm": {"gt": 0, "lt": 1},
    "reinit_inflation": {"ge": 1},
}
# keyword bounds passed to as_int for each integer field
_INT_BOUNDS: dict[str, dict[str, Any]] = {
    "nis_window": {"ge": 0, "le": 100},
    "reinit_window": {"ge": 3, "le": 100},
}


def _validate(d: dict[str, Any], field: str) -> dict[str, Any]:
    """Check and convert each given value; returns the converted mapping."""
    out: dict[str, Any] = {}
    for key, value in d.items():
        name = f"{field}.{key}"
        if key == "kernel":
            out[key] = as_choice(value, name, KERNELS)
        elif key == "prior_velocity":
            out[key] = as_choice(value, name, PRIOR_VELOCITIES)
        elif key == "sigma_eps" and value is None:
            out[key] = None  # from the target's motion model
        elif key in AUTO_FIELDS and isinstance(value, str):
            if value != AUTO:
                bounds = _FLOAT_BOUNDS[key]
                raise fail(name, value, f"{AUTO!r} or a finite number > 0 ({bounds['unit']})")
            out[key] = AUTO
        elif key in _FLOAT_BOUNDS:
            out[key] = as_float(value, name, **_FLOAT_BOUNDS[key])
        elif key in _INT_BOUNDS:
            out[key] = as_int(value, name, **_INT_BOUNDS[key])
        else:  # pragma: no cover - check_keys has already rejected it
            raise ConfigError(f"{field}: unknown key {key!r}")
    return out


def _check_combination(d: dict[str, Any], field: str) -> None:
    """Rules across fields of a complete, converted mapping (every field present)."""
    if d["prior_range_std_m"] == AUTO and d["prior_range_m"] != AUTO:
        raise fail(
            f"{field}.prior_range_std_m",
            AUTO,
            f"{AUTO!r} only with prior_range_m: {AUTO} (the spread of the law's range); "
            f"with prior_range_m: {d['prior_range_m']:g}, a finite number > 0 (m)",
        )
