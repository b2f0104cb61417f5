"""Settings of the target-chain quantizer: :class:`QuantizerConfig` and its validation."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

from bot_env.validation import as_choice, as_float, as_int, check_keys

__all__ = ["METHODS", "QuantizerConfig"]


@dataclass(frozen=True)
class QuantizerConfig:
    """Settings of :func:`~agents.planning.quantization.quantize_chain`.

    Attributes
    ----------
    n_points : int
        Grid size ``M`` (points per time step), >= 1.
    n_runs : int
        Number ``NR`` of simulated trajectories the caller should draw (``quantize_chain``
        uses every trajectory it is given).
    gamma_scale : float
        ``A = gamma_scale * M`` in the CLVQ step ``gamma_n = A / (A + n)``, > 0.
    lloyd_iters : int
        Lloyd (k-means) passes after CLVQ, >= 0 (0 = none). ``"gaussian"``: passes on fresh
        batches of ``fresh_batch`` draws (anisotropic laws only).
    method : str
        ``"clvq"`` (default, the paper's Algorithm 1): CLVQ and Lloyd on the ``NR`` given
        samples. ``"gaussian"``: the Gaussian with the samples' mean and covariance quantized
        from the law itself (:func:`agents.planning.gaussian_grids.gaussian_centers`).
    fresh_samples : int
        ``"gaussian"``, anisotropic laws: length of the CLVQ stream of fresh draws, >= 0.
    fresh_batch : int
        ``"gaussian"``, anisotropic laws: fresh draws per Lloyd pass, >= 1.
    isotropy_tol : float
        ``"gaussian"``: a law whose covariance eigenvalues satisfy ``max <= (1 + tol) min``
        (over its non-degenerate axes) is isotropic and gets the mapped standard grid, >= 0.
    """

    n_points: int = 100
    n_runs: int = 20_000
    gamma_scale: float = 10.0
    lloyd_iters: int = 3
    method: str = "clvq"
    fresh_samples: int = 1_000_000
    fresh_batch: int = 200_000
    isotropy_tol: float = 0.25

    def __post_init__(self) -> None:
        for name, value in _validated(vars(self), "quantizer").items():
            object.__setattr__(self, name, value)  # e.g. 100.0 -> 100

    @classmethod
    def from_dict(cls, spec: Mapping[str, Any], field: str = "quantizer") -> QuantizerConfig:
        """Build from a mapping (e.g. a YAML block); unknown keys and bad values raise.

        Raises
        ------
        bot_env.validation.ConfigError
            Naming the field (``quantizer.n_points`` ...), the value and what is allowed.
        """
        defaults = {f.name: f.default for f in fields(cls)}
        values = check_keys(spec, field, optional=list(defaults))
        return cls(**_validated({**defaults, **values}, field))


METHODS = ("clvq", "gaussian")


def _validated(values: Mapping[str, Any], field: str) -> dict[str, Any]:
    """Check and convert the settings; ``field`` is the dotted prefix used in messages."""
    return {
        "n_points": as_int(values["n_points"], f"{field}.n_points", ge=1),
        "n_runs": as_int(values["n_runs"], f"{field}.n_runs", ge=1),
        "gamma_scale": as_float(values["gamma_scale"], f"{field}.gamma_scale", gt=0),
        "lloyd_iters": as_int(values["lloyd_iters"], f"{field}.lloyd_iters", ge=0),
        "method": as_choice(values["method"], f"{field}.method", METHODS),
        "fresh_samples": as_int(values["fresh_samples"], f"{field}.fresh_samples", ge=0),
        "fresh_batch": as_int(values["fresh_batch"], f"{field}.fresh_batch", ge=1),
        "isotropy_tol": as_float(values["isotropy_tol"], f"{field}.isotropy_tol", ge=0),
    }
