"""Settings of the onboard TMA filter (the carrier's Unscented Kalman filter).

All values have defaults; a YAML ``tma:`` block may override any of them and nothing else.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from bot_env.models.measurement import NOMINAL_SOUND_SPEED
from bot_env.validation import ConfigError, as_choice, as_float, as_int, check_keys, fail

KERNELS = ("numba", "filterpy")
#: the value of a prior setting that takes it from the target law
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
    bearing_std_deg, frequency_std_hz : float
        Standard deviations of a measured bearing (deg; R and the prior's cross-bearing spread)
        and a measured (received) frequency (Hz).
    sigma_eps : float or None
        Acceleration noise of the filter's NCV motion model (m/s^2). None (the default): the
        target's own ``sigma_eps``; a number overrides it (a mismatched filter, on purpose).
    f0_drift_std_hz : float
        Random-walk standard deviation of the rest frequency f0 per filter step (Hz).
    prior_range_m, prior_range_std_m : float or "auto"
        Range (m) at which the target is placed along the first bearing and its standard
        deviation (m), or ``"auto"``: from the target's initial law (the mission brief, not the
        draw) carried to the track's start (:func:`bot_env.tma.priors.range_prior`; the std
        ``"auto"`` only with ``prior_range_m: auto``).
    prior_velocity, prior_speed_std_mps : {"zero", "auto"}, float
        Prior velocity (vx, vy) of a new or re-initialised track: 0 +- ``prior_speed_std_mps``
        (m/s) per component, or the initial law carried to the track's start, uncorrelated with
        the position (:meth:`bot_env.tma.priors.TargetLaw.velocity_at`; docs/benchmarks.md).
    prior_f0_std_hz : float
        Standard deviation of the prior rest frequency (Hz) around the first measured one.
    sound_speed : float
        Sound speed c (m/s) of the Doppler model ``f = f0 (1 - rdot / c)``.
    alpha, beta, kappa : float
        Merwe scaled sigma points: ``alpha sqrt(n + kappa)`` standard deviations from the mean
        (0 < alpha <= 1), the covariance weights' prior parameter (2: optimal for a Gaussian),
        the secondary scaling (0, Van der Merwe's, keeps ``n + kappa`` > 0). ``alpha`` 0.3 keeps
        the points inside the prior's ~0.5 range-to-range-std ratio (none behind the carrier,
        which would flip its bearing); the textbook 1e-3 gives weights of order -1e6 (4 repairs
        in 24,000 steps, 0.3 none, for the same accuracy).
    kernel : {"numba", "filterpy"}
        The numba kernel (one call for all filters, :mod:`bot_env.tma.ukf_kernel`) or filterpy's
        UKF (the reference, filter by filter: :mod:`bot_env.tma.ukf_filterpy`); equal to rounding.
    nis_window, nis_false_alarm : int, float
        Divergence test: a track is declared diverged when the sum of the NIS of its W latest
        updates exceeds the ``1 - nis_false_alarm`` quantile of chi-square(2 W), once W updates
        were made since it (re)started; W = 0 turns the test off.
    reinit_window, reinit_inflation : int, float
        Number of latest measurements (>= 3) that a re-initialisation fits
        (:mod:`bot_env.tma.recovery`), and the factor (>= 1) by which it deflates their information.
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
        spec, field : Mapping or None, str
            The ``tma`` block (None: all defaults) and its dotted path, for error messages.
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
