"""Settings of the onboard TMA filter (the carrier's Unscented Kalman filter).

All values have defaults; a YAML ``tma:`` block may override any of them and nothing else.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from bot_env.models.geometry import NOMINAL_SOUND_SPEED
from bot_env.validation import ConfigError, as_choice, as_float, check_keys

KERNELS = ("filterpy", "numba")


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
        Acceleration noise of the filter's NCV motion model (m/s^2), as in
        :class:`bot_env.models.targets.NCVTargetModel`. None (the default): the target's own
        ``sigma_eps`` (one source for the parameter); a number overrides it, e.g. to study a
        mismatched filter, and the scenario summary says so.
    f0_drift_std_hz : float
        Random-walk standard deviation of the rest frequency f0 per filter step (Hz).
    prior_range_m : float
        Range (m) at which the target is placed along the first bearing.
    prior_range_std_m : float
        Standard deviation of that range (m), i.e. the along-bearing position spread.
    prior_speed_std_mps : float
        Standard deviation of each velocity component of the prior (m/s); the mean is 0.
    prior_f0_std_hz : float
        Standard deviation of the prior rest frequency (Hz); its mean is the first measured
        frequency.
    sound_speed : float
        Sound speed c (m/s) of the Doppler model ``f = f0 (1 - rdot / c)``.
    alpha : float
        Spread of the Merwe scaled sigma points (dimensionless, 0 < alpha <= 1). The points lie
        at ``alpha sqrt(n + kappa)`` standard deviations from the mean. The default 0.3 keeps
        them inside the ~0.5 range-to-range-std ratio of the prior (no sigma point behind the
        carrier, which would flip its bearing by 180 deg) while sampling enough of the
        nonlinearity. The textbook 1e-3 gives weights of order -1e6: over 24,000 simulated
        steps it needed 4 covariance repairs, 0.3 none, for the same accuracy.
    beta : float
        Prior-distribution parameter of the covariance weights; 2 is optimal for a Gaussian.
    kappa : float
        Secondary scaling parameter. The default 0 (Van der Merwe's choice) keeps ``n + kappa``
        positive for the 5-D state; ``3 - n = -2`` is the other common choice.
    kernel : {"filterpy", "numba"}
        Implementation of the filter: filterpy's ``UnscentedKalmanFilter`` (reference) or the
        numba port of the same mathematics (faster, compiled on first use).
    """

    bearing_std_deg: float = 1.0
    frequency_std_hz: float = 0.05
    sigma_eps: float | None = None
    f0_drift_std_hz: float = 1e-4
    prior_range_m: float = 10_000.0
    prior_range_std_m: float = 5_000.0
    prior_speed_std_mps: float = 5.0
    prior_f0_std_hz: float = 2.0
    sound_speed: float = NOMINAL_SOUND_SPEED
    alpha: float = 0.3
    beta: float = 2.0
    kappa: float = 0.0
    kernel: str = "filterpy"

    def __post_init__(self) -> None:
        _validate(asdict(self), "tma")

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
        d = check_keys(spec, field, optional=list(cls.__dataclass_fields__))
        return cls(**_validate(d, field))

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form (for metadata and logs)."""
        return asdict(self)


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
}


def _validate(d: dict[str, Any], field: str) -> dict[str, Any]:
    """Check and convert each given value; returns the converted mapping."""
    out: dict[str, Any] = {}
    for key, value in d.items():
        name = f"{field}.{key}"
        if key == "kernel":
            out[key] = as_choice(value, name, KERNELS)
        elif key == "sigma_eps" and value is None:
            out[key] = None  # from the target's motion model
        elif key in _FLOAT_BOUNDS:
            out[key] = as_float(value, name, **_FLOAT_BOUNDS[key])
        else:  # pragma: no cover - check_keys has already rejected it
            raise ConfigError(f"{field}: unknown key {key!r}")
    return out
