"""The planning grid of a transmission-loss field and the PyRAM solver settings.

The defaults were chosen by the convergence study in ``benchmarks/tl_convergence.py``
(documented in ``docs/acoustics.md``): every field computed with them differs from one computed
at twice the resolution by well under 1 dB on average over the planning grid.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from bot_env.validation import as_float, as_int, check_keys


@dataclass(frozen=True)
class FieldGrid:
    """The output grid of a field: regular in range and receiver depth, both from 0.

    Attributes
    ----------
    max_range : float
        Last range (m) of the grid.
    range_step : float
        Spacing of range cells (m).
    max_depth : float
        Deepest receiver depth (m); the grid stops at the sea floor if that is shallower.
    depth_step : float
        Spacing of depth cells (m).
    """

    max_range: float = 40_000.0
    range_step: float = 50.0
    max_depth: float = 1_000.0
    depth_step: float = 5.0

    def __post_init__(self) -> None:
        as_float(self.max_range, "grid.max_range", gt=0, le=500_000, unit="m")
        as_float(self.range_step, "grid.range_step", gt=0, le=self.max_range, unit="m")
        as_float(self.max_depth, "grid.max_depth", gt=0, le=11_000, unit="m")
        as_float(self.depth_step, "grid.depth_step", gt=0, le=self.max_depth, unit="m")

    @classmethod
    def from_dict(cls, spec: Any, field: str = "grid") -> FieldGrid:
        """Build from a YAML mapping; unknown keys are an error."""
        d = check_keys(spec, field, optional=["max_range", "range_step", "max_depth", "depth_step"])
        return cls(**{k: as_float(v, f"{field}.{k}", gt=0) for k, v in d.items()})

    def to_dict(self) -> dict[str, float]:
        """Plain-dict form (for cache keys and metadata)."""
        return {k: float(v) for k, v in asdict(self).items()}


@dataclass(frozen=True)
class SolverSettings:
    """How PyRAM is run and how its output is turned into a planning field.

    Attributes
    ----------
    dr_wavelengths : float
        PyRAM range step in wavelengths (lambda = 1500 m/s / f). PyRAM's own default is
        ``pade_terms`` wavelengths, too coarse in deep water (see ``docs/acoustics.md``).
        With ``cell_average`` the step is never longer than the grid's range step.
    dz_wavelengths : float
        PyRAM depth step in wavelengths; with ``cell_average`` never longer than half the
        grid's depth step.
    pade_terms : int
        Number of Pade terms (PyRAM's ``np``).
    stability_terms : int
        Number of stability constraints (PyRAM's ``ns``).
    absorbing_layer_wavelengths : float
        Thickness of the absorbing layer below the seabed, in wavelengths (PyRAM's ``lyrw``).
    near_field_cone_deg : float
        Cells seen from the source at more than this angle from horizontal are outside the
        parabolic equation's validity; they are replaced by spherical spreading.
    cell_average : bool
        Average intensity over each output cell (True, the default for planning) or
        point-sample the solver grid like PyRAM's own output (False).
    """

    dr_wavelengths: float = 3.0
    dz_wavelengths: float = 0.025
    pade_terms: int = 8
    stability_terms: int = 1
    absorbing_layer_wavelengths: float = 20.0
    near_field_cone_deg: float = 65.0
    cell_average: bool = True

    def __post_init__(self) -> None:
        as_float(self.dr_wavelengths, "solver.dr_wavelengths", gt=0, le=50)
        as_float(self.dz_wavelengths, "solver.dz_wavelengths", gt=0, le=1)
        as_int(self.pade_terms, "solver.pade_terms", ge=1, le=12)
        as_int(self.stability_terms, "solver.stability_terms", ge=0, le=2)
        as_float(self.absorbing_layer_wavelengths, "solver.absorbing_layer_wavelengths", gt=0)
        as_float(self.near_field_cone_deg, "solver.near_field_cone_deg", gt=0, le=90, unit="deg")
        if not isinstance(self.cell_average, bool):
            raise TypeError(f"solver.cell_average: got {self.cell_average!r}; allowed: true/false")

    @classmethod
    def from_dict(cls, spec: Any, field: str = "solver") -> SolverSettings:
        """Build from a YAML mapping; unknown keys are an error."""
        d = check_keys(spec, field, optional=list(cls.__dataclass_fields__))
        return cls(**d)

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form (for cache keys and metadata)."""
        return asdict(self)
