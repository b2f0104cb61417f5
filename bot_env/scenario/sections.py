"""The parsers of a scenario's sections: each value checked where it is read.

One function per section of a scenario mapping (``ocean``, ``area``, ``carrier``,
``targets``, ``sonar``, ``tma``, ``fields``, ``cost``); each raises a
:class:`~bot_env.validation.ConfigError` naming the field, the bad value and what is allowed
(``docs/validation.md``). The rules across sections are in :mod:`bot_env.scenario.checks`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from bot_env.acoustics.settings import FieldGrid, SolverSettings
from bot_env.acoustics.sonar import PassiveSonar
from bot_env.costs import CostConfig
from bot_env.models.carrier import ActionLattice, Manoeuvre, NominalCourse
from bot_env.models.targets import NCVTargetModel
from bot_env.ocean import Ocean, load_ocean, shipped_oceans
from bot_env.scenario.bounds import (
    MAX_COORDINATE_M,
    MAX_FREQUENCY_HZ,
    MAX_POSITION_STD_M,
    MAX_TARGET_SPEED_MPS,
    MAX_VELOCITY_STD_MPS,
    MIN_FREQUENCY_HZ,
    TMA_BOUNDS,
)
from bot_env.scenario.config import CarrierConfig, CarrierSonarConfig, TargetConfig
from bot_env.validation import (
    ConfigError,
    as_float,
    as_float_array,
    as_int,
    as_str,
    check_keys,
    fail,
)

#: per (x, vx, y, vy) component: the bound on |initial_mean| and on the initial std
_STATE_BOUNDS = (
    (MAX_COORDINATE_M, MAX_POSITION_STD_M, "m"),
    (MAX_TARGET_SPEED_MPS, MAX_VELOCITY_STD_MPS, "m/s"),
    (MAX_COORDINATE_M, MAX_POSITION_STD_M, "m"),
    (MAX_TARGET_SPEED_MPS, MAX_VELOCITY_STD_MPS, "m/s"),
)


def vector(value: Any, field: str, n: int, max_abs: float | None = None) -> np.ndarray:
    """``value`` as a float array of ``n`` numbers, each within ``[-max_abs, max_abs]`` if given.

    Raises
    ------
    ConfigError
        Naming ``field`` (and the index of a bad entry).
    """
    arr = as_float_array(value, field)
    if arr.shape != (n,):
        raise fail(field, value, f"a list of {n} numbers")
    if max_abs is not None:
        for i, x in enumerate(arr.tolist()):
            as_float(x, f"{field}[{i}]", ge=-max_abs, le=max_abs)
    return arr


def parse_area(spec: Any) -> dict[str, tuple[float, float]]:
    """``area``: the ``x`` and ``y`` limits (m), each ``[min, max]`` with min < max."""
    area = check_keys(spec, "area", required=["x", "y"])
    ranges = {}
    for axis in ("x", "y"):
        lim = vector(area[axis], f"area.{axis}", 2, max_abs=MAX_COORDINATE_M)
        if lim[0] >= lim[1]:
            raise fail(f"area.{axis}", lim.tolist(), "[min, max] with min < max (m)")
        ranges[axis] = (float(lim[0]), float(lim[1]))
    return ranges


def parse_ocean(spec: Any) -> Ocean:
    """``ocean``: a mapping, the name of a shipped ocean or the path of an ocean YAML file."""
    if isinstance(spec, Ocean):
        return spec
    if isinstance(spec, dict):
        return Ocean.from_dict(spec, "ocean")
    allowed = f"a shipped ocean {shipped_oceans()}, the path of an ocean YAML file, or a mapping"
    text = as_str(spec, "ocean", allowed=allowed)
    path = Path(text)
    if text.endswith((".yaml", ".yml")) or path.is_file():
        if not path.is_file():
            raise fail("ocean", text, f"an existing ocean YAML file; or {allowed}")
        return load_ocean(path)
    if text not in shipped_oceans():
        raise fail("ocean", text, allowed)
    return load_ocean(text)


def parse_carrier(spec: Any, ocean: Ocean, field: str = "carrier") -> CarrierConfig:
    """``carrier``: its start, nominal course, control lattice, depth limits and tonal.

    Parameters
    ----------
    spec : Any
        The section's mapping.
    ocean : Ocean
        The scenario's ocean (its shallowest floor bounds the depths).
    field : str
        The section's name in error messages.

    Raises
    ------
    ConfigError
        For a bad value, margins that leave no water, or a start depth outside them.
    """
    d = check_keys(
        spec,
        field,
        required=[
            "position",
            "speed",
            "heading_deg",
            "lattice",
            "source_level",
            "radiated_frequency",
        ],
        optional=["manoeuvres", "surface_margin", "bottom_margin", "max_operating_depth"],
    )
    position = vector(d["position"], f"{field}.position", 3, max_abs=MAX_COORDINATE_M)
    course = _parse_course(d, field)
    surface, bottom, max_op = _parse_depth_margins(d, ocean, field)
    _check_start_depth(position, surface, min(max_op, ocean.min_depth - bottom), field)
    return CarrierConfig(
        position=position,
        course=course,
        lattice=ActionLattice.from_dict(d["lattice"], f"{field}.lattice"),
        surface_margin=surface,
        bottom_margin=bottom,
        max_operating_depth=max_op,
        source_level=_source_level(d["source_level"], f"{field}.source_level"),
        radiated_frequency=_frequency(d["radiated_frequency"], f"{field}.radiated_frequency"),
    )


def _frequency(value: Any, field: str) -> float:
    """A tonal or radiated frequency (Hz), in the passive-sonar band PyRAM is run in."""
    return as_float(value, field, ge=MIN_FREQUENCY_HZ, le=MAX_FREQUENCY_HZ, unit="Hz")


def _source_level(value: Any, field: str) -> float:
    """A source level (dB re 1 uPa^2 @ 1 m)."""
    return as_float(value, field, ge=0, le=250, unit="dB re 1 uPa^2 @ 1 m")


def _parse_course(d: dict[str, Any], field: str) -> NominalCourse:
    """The carrier's nominal course: speed, heading and scripted turns."""
    mans = d.get("manoeuvres") or []
    if not isinstance(mans, list):
        raise fail(f"{field}.manoeuvres", mans, "a list of turns")
    return NominalCourse(
        speed=as_float(d["speed"], f"{field}.speed", ge=0, le=25, unit="m/s"),
        heading_deg=as_float(d["heading_deg"], f"{field}.heading_deg", ge=-360, le=360, unit="deg"),
        manoeuvres=tuple(
            Manoeuvre.from_dict(m, f"{field}.manoeuvres[{i}]") for i, m in enumerate(mans)
        ),
    )


def _parse_depth_margins(d: dict[str, Any], ocean: Ocean, field: str) -> tuple[float, float, float]:
    """(surface_margin, bottom_margin, max_operating_depth) in m, leaving water between them."""
    surface = as_float(d.get("surface_margin", 20.0), f"{field}.surface_margin", ge=0, unit="m")
    bottom = as_float(d.get("bottom_margin", 50.0), f"{field}.bottom_margin", ge=0, unit="m")
    max_op = as_float(
        d.get("max_operating_depth", 600.0), f"{field}.max_operating_depth", gt=surface, unit="m"
    )
    if ocean.min_depth - bottom <= surface:
        raise ConfigError(
            f"{field}: the sea floor ({ocean.min_depth:g} m) less bottom_margin ({bottom:g} m) "
            f"leaves no water below surface_margin ({surface:g} m)"
        )
    return surface, bottom, max_op


def _check_start_depth(position: np.ndarray, surface: float, deepest: float, field: str) -> None:
    """The carrier starts between the surface margin and its deepest allowed depth."""
    if not surface <= position[2] <= deepest:
        raise fail(
            f"{field}.position[2]",
            float(position[2]),
            f"a depth in [{surface:g}, {deepest:g}] m (surface margin to the deepest "
            "allowed depth)",
        )


def parse_targets(spec: Any, ocean: Ocean, dt: float) -> tuple[TargetConfig, ...]:
    """``targets``: a non-empty list of targets (:func:`parse_target`)."""
    if not isinstance(spec, list) or not spec:
        raise fail("targets", spec, "a non-empty list of targets")
    return tuple(parse_target(t, ocean, dt, f"targets[{i}]") for i, t in enumerate(spec))


def parse_target(spec: Any, ocean: Ocean, dt: float, field: str) -> TargetConfig:
    """One target (``field``, also its default name): depth, initial law, motion noise, tonal.

    ``dt`` (s) is the time step of its motion model; it must be above ``ocean``'s floor.
    """
    d = check_keys(
        spec,
        field,
        required=["depth", "initial_mean", "sigma_eps", "tonal_frequency", "source_level"],
        optional=["name", "initial_std", "initial_cov"],
    )
    depth = as_float(d["depth"], f"{field}.depth", gt=0, unit="m")
    if depth >= ocean.min_depth:
        raise fail(f"{field}.depth", depth, f"< the sea floor ({ocean.min_depth:g} m)")
    mean = vector(d["initial_mean"], f"{field}.initial_mean", 4)
    for i, (x, (bound, _, unit)) in enumerate(zip(mean.tolist(), _STATE_BOUNDS, strict=True)):
        as_float(x, f"{field}.initial_mean[{i}]", ge=-bound, le=bound, unit=unit)
    cov = _parse_initial_cov(d, field)
    name = as_str(d.get("name", field), f"{field}.name")
    return TargetConfig(
        name=name,
        depth=depth,
        initial_mean=mean,
        initial_cov=cov,
        model=NCVTargetModel(
            dt, as_float(d["sigma_eps"], f"{field}.sigma_eps", ge=0, le=1, unit="m/s^2")
        ),
        tonal_frequency=_frequency(d["tonal_frequency"], f"{field}.tonal_frequency"),
        source_level=_source_level(d["source_level"], f"{field}.source_level"),
    )


def _parse_initial_cov(d: dict[str, Any], field: str) -> np.ndarray:
    """A target's initial covariance (4, 4): ``initial_cov``, or ``initial_std`` squared."""
    if "initial_std" in d and "initial_cov" in d:
        raise ConfigError(f"{field}: give at most one of 'initial_std' and 'initial_cov'")
    if "initial_cov" in d:
        cov = as_float_array(d["initial_cov"], f"{field}.initial_cov", ndim=2)
        if cov.shape != (4, 4) or not np.allclose(cov, cov.T):
            raise fail(f"{field}.initial_cov", d["initial_cov"], "a symmetric 4x4 matrix")
        for i, (_, bound, unit) in enumerate(_STATE_BOUNDS):
            as_float(
                float(cov[i, i]), f"{field}.initial_cov[{i}][{i}]", ge=0, le=bound**2, unit=unit
            )
        if np.linalg.eigvalsh(cov).min() < -1e-9:
            raise fail(f"{field}.initial_cov", d["initial_cov"], "a positive semi-definite matrix")
    else:
        std = vector(d.get("initial_std", [0.0] * 4), f"{field}.initial_std", 4)
        for i, (x, (_, bound, unit)) in enumerate(zip(std.tolist(), _STATE_BOUNDS, strict=True)):
            as_float(x, f"{field}.initial_std[{i}]", ge=0, le=bound, unit=unit)
        cov = np.diag(std**2)
    return cov


def parse_sonar(spec: Any, field: str = "sonar") -> CarrierSonarConfig:
    """``sonar``: the carrier's passive-sonar equation and its measurement noise."""
    d = check_keys(
        spec,
        field,
        required=[
            "noise_level",
            "directivity_index",
            "detection_threshold",
            "bearing_std_deg",
            "frequency_std_hz",
        ],
        optional=["se_sigma_db", "require_detection"],
    )
    eq_keys = ("noise_level", "directivity_index", "detection_threshold", "se_sigma_db")
    equation = PassiveSonar.from_dict({k: d[k] for k in eq_keys if k in d}, field)
    require = d.get("require_detection", True)
    if not isinstance(require, bool):
        raise fail(f"{field}.require_detection", require, "true or false")
    return CarrierSonarConfig(
        equation=equation,
        bearing_std_deg=as_float(
            d["bearing_std_deg"], f"{field}.bearing_std_deg", gt=0, le=30, unit="deg"
        ),
        frequency_std_hz=as_float(
            d["frequency_std_hz"], f"{field}.frequency_std_hz", gt=0, le=100, unit="Hz"
        ),
        require_detection=require,
    )


def parse_tma(spec: Any, sonar: CarrierSonarConfig) -> Any:
    """The ``tma`` block (None if absent); measurement noise defaults to the sonar's.

    On top of :class:`~bot_env.tma.TMAConfig`'s own checks: :data:`TMA_BOUNDS` and
    :func:`~bot_env.tma.model.check_sigma_spread` (``alpha^2 (5 + kappa)`` away from 0).
    """
    if spec is None:
        return None
    from bot_env.tma import TMAConfig
    from bot_env.tma.model import check_sigma_spread

    if not isinstance(spec, dict):
        raise fail("tma", spec, "a mapping of TMA settings (see bot_env/tma/config.py)")
    tma_spec = {
        "bearing_std_deg": sonar.bearing_std_deg,
        "frequency_std_hz": sonar.frequency_std_hz,
        **spec,
    }
    config = TMAConfig.from_dict(tma_spec, "tma")
    for key, bounds in TMA_BOUNDS.items():
        value = getattr(config, key)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            as_float(value, f"tma.{key}", **bounds)
    check_sigma_spread(config)
    return config


#: the float settings of ``fields.solver`` and the bounds checked at load
_SOLVER_FLOATS: dict[str, dict[str, Any]] = {
    "dr_wavelengths": {"gt": 0, "le": 50},
    "dz_wavelengths": {"gt": 0, "le": 1},
    "absorbing_layer_wavelengths": {"gt": 0, "le": 1000},
    "near_field_cone_deg": {"gt": 0, "le": 90, "unit": "deg"},
}
#: ``fields.grid``: each value's upper bound (a number, or the key it may not exceed) and unit
_GRID_BOUNDS: dict[str, tuple[Any, str]] = {
    "max_range": (500_000.0, "m"),
    "range_step": ("max_range", "m"),
    "max_depth": (11_000.0, "m"),
    "depth_step": ("max_depth", "m"),
}
#: the integer settings of ``fields.solver``: (smallest, largest)
_SOLVER_INTS = {"pade_terms": (1, 12), "stability_terms": (0, 2)}


def parse_fields(spec: Any) -> tuple[FieldGrid, SolverSettings]:
    """``fields``: the TL grid and the PyRAM solver settings, each value checked by name.

    The integer settings go through :func:`~bot_env.validation.as_int` (``pade_terms: 8.0`` is
    the int 8; ``8.5``, ``"8"`` and ``true`` are errors), so PyRAM never sees a float there.
    """
    d = check_keys(spec, "fields", optional=["grid", "solver"])
    grid_spec = check_keys(d.get("grid", {}), "fields.grid", optional=list(_GRID_BOUNDS))
    values = {**FieldGrid().to_dict(), **grid_spec}
    for key, (limit, unit) in _GRID_BOUNDS.items():  # named in full (FieldGrid says "grid.")
        upper = float(values[limit]) if isinstance(limit, str) else float(limit)
        values[key] = as_float(values[key], f"fields.grid.{key}", gt=0, le=upper, unit=unit)
        if key in grid_spec:
            grid_spec[key] = values[key]
    grid = FieldGrid.from_dict(grid_spec, "fields.grid")
    solver = check_keys(
        d.get("solver", {}), "fields.solver", optional=list(SolverSettings.__dataclass_fields__)
    )
    for key, (lo, hi) in _SOLVER_INTS.items():
        if key in solver:
            solver[key] = as_int(solver[key], f"fields.solver.{key}", ge=lo, le=hi)
    for key, bounds in _SOLVER_FLOATS.items():
        if key in solver:
            solver[key] = as_float(solver[key], f"fields.solver.{key}", **bounds)
    if "cell_average" in solver and not isinstance(solver["cell_average"], bool):
        raise fail("fields.solver.cell_average", solver["cell_average"], "true or false")
    return grid, SolverSettings(**solver)


def parse_cost(spec: Any, n_targets: int) -> CostConfig:
    """``cost`` (:meth:`CostConfig.from_dict`) with the hide factor's thresholds bounded."""
    if isinstance(spec, dict):
        for key in ("low_db", "high_db"):
            if key in spec:
                as_float(spec[key], f"cost.{key}", ge=0, le=1000, unit="dB")
    cost = CostConfig.from_dict(spec, n_targets)
    if cost.hide.high_db - cost.hide.low_db < 0.1:
        raise fail(
            "cost.high_db",
            cost.hide.high_db,
            f">= cost.low_db + 0.1 dB (low_db {cost.hide.low_db:g} dB)",
        )
    return cost
