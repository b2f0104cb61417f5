"""Scenario files: everything that defines an episode, loaded from YAML and validated.

The four scenarios of the paper live in ``configs/scenarios/scenarioN.yaml``; a user's file
with the same keys works the same way (``BOTEnv(scenario="path/to/mine.yaml")``). A file may
inherit from another with ``base: NAME_OR_PATH`` and list only what differs (scenario 4 is
scenario 3 with another cost). Overrides given to ``gym.make(id, **overrides)`` are deep-merged
into the file before validation, so a typo in an override is reported like a typo in the file.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from bot_env.acoustics.run_estimate import (  # re-exported: the limits load_scenario checks
    MAX_FIELD_MEMORY_BYTES as MAX_FIELD_MEMORY_BYTES,
)
from bot_env.acoustics.run_estimate import (
    MAX_FIELD_SECONDS as MAX_FIELD_SECONDS,
)
from bot_env.acoustics.run_estimate import (
    PYRAM_SECONDS_PER_UNIT as PYRAM_SECONDS_PER_UNIT,
)
from bot_env.acoustics.run_estimate import (
    SLOW_FIELD_SECONDS as SLOW_FIELD_SECONDS,
)
from bot_env.acoustics.run_estimate import FieldCost as FieldCost
from bot_env.acoustics.run_estimate import SlowFieldWarning as SlowFieldWarning
from bot_env.acoustics.run_estimate import check_field_cost
from bot_env.acoustics.run_estimate import field_cost as field_cost
from bot_env.acoustics.settings import FieldGrid, SolverSettings
from bot_env.acoustics.sonar import PassiveSonar
from bot_env.costs import CostConfig
from bot_env.models.carrier import ActionLattice, Manoeuvre, NominalCourse, OperatingLimits
from bot_env.models.targets import NCVTargetModel
from bot_env.ocean import Ocean, load_ocean, shipped_oceans
from bot_env.paths import config_dir
from bot_env.validation import (
    ConfigError,
    as_choice,
    as_float,
    as_float_array,
    as_int,
    as_str,
    check_keys,
    fail,
    to_plain,
)

STATE_SOURCES = ("true", "tma")
#: the settings a field's PyRAM cost depends on, named when a field is refused
COST_SETTINGS = (
    "fields.solver.dz_wavelengths, fields.solver.dr_wavelengths, "
    "fields.solver.absorbing_layer_wavelengths, fields.solver.pade_terms, "
    "fields.grid.range_step, fields.grid.depth_step, fields.grid.max_range"
)

# ---- physical bounds (docs/validation.md): what the physics or the cost forbid ---------------
#: largest |coordinate| (m) of the area and of a target's initial mean position: 10,000 km,
#: beyond any ocean basin. With the speed and standard-deviation bounds below, every range, TL,
#: cost and reward of a mission stays a finite float
MAX_COORDINATE_M = 1e7
#: largest |vx|, |vy| (m/s) of a target's initial mean velocity (about 200 kn)
MAX_TARGET_SPEED_MPS = 100.0
#: largest standard deviation (m) of a target's initial position, per axis (1000 km)
MAX_POSITION_STD_M = 1e6
#: largest standard deviation (m/s) of a target's initial velocity, per axis
MAX_VELOCITY_STD_MPS = 50.0
#: largest ``reward_scale``: a step's reward stays within float32 range (SB3 stores rewards as
#: float32) for any cost below 1e35 dB
MAX_REWARD_SCALE = 1e3
#: tonal and radiated frequencies (Hz): the passive-sonar band PyRAM is run in here
MIN_FREQUENCY_HZ = 10.0
MAX_FREQUENCY_HZ = 20_000.0
#: bounds the scenario adds to the ``tma`` block (on top of ``TMAConfig``'s own): each keeps
#: the filter's arithmetic finite. filterpy's sigma points divide by alpha^2 (5 + kappa)
TMA_BOUNDS: dict[str, dict[str, Any]] = {
    "alpha": {"ge": 1e-3, "le": 1},
    "beta": {"ge": 0, "le": 100},
    "kappa": {"gt": -5, "le": 100},
    "frequency_std_hz": {"gt": 0, "le": 100, "unit": "Hz"},
    "sigma_eps": {"ge": 0, "le": 1, "unit": "m/s^2"},
    "f0_drift_std_hz": {"ge": 0, "le": 10, "unit": "Hz per step"},
    "prior_range_m": {"gt": 0, "le": MAX_COORDINATE_M, "unit": "m"},
    "prior_range_std_m": {"gt": 0, "le": MAX_COORDINATE_M, "unit": "m"},
    "prior_speed_std_mps": {"gt": 0, "le": 100, "unit": "m/s"},
    "prior_f0_std_hz": {"gt": 0, "le": 1000, "unit": "Hz"},
    "sound_speed": {"ge": 1000, "le": 2000, "unit": "m/s"},
    "reinit_inflation": {"ge": 1, "le": 1000},
}


@dataclass(frozen=True)
class CarrierConfig:
    """The carrier's start, course, control lattice, limits and radiated tonal."""

    position: np.ndarray  # (3,) m
    course: NominalCourse
    lattice: ActionLattice
    surface_margin: float  # m
    bottom_margin: float  # m
    max_operating_depth: float  # m
    source_level: float  # dB re 1 uPa^2 @ 1 m
    radiated_frequency: float  # Hz


@dataclass(frozen=True)
class TargetConfig:
    """One target: depth, initial law N(mean, cov) of (x, vx, y, vy), motion noise, tonal."""

    name: str
    depth: float  # m
    initial_mean: np.ndarray  # (4,)
    initial_cov: np.ndarray  # (4, 4)
    model: NCVTargetModel
    tonal_frequency: float  # Hz
    source_level: float  # dB re 1 uPa^2 @ 1 m


@dataclass(frozen=True)
class CarrierSonarConfig:
    """The carrier's passive sonar: the sonar equation terms plus measurement noise."""

    equation: PassiveSonar
    bearing_std_deg: float
    frequency_std_hz: float
    require_detection: bool


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (see ``configs/scenarios/scenario1.yaml`` for every key)."""

    name: str
    description: str
    ocean: Ocean
    time_step: float
    horizon_steps: int
    prefix_steps: int
    x_range: tuple[float, float]
    y_range: tuple[float, float]
    carrier: CarrierConfig
    targets: tuple[TargetConfig, ...]
    sonar: CarrierSonarConfig
    target_sonar: PassiveSonar
    cost: CostConfig
    reward_scale: float
    state_source: str
    tma: Any  # bot_env.tma.TMAConfig or None
    grid: FieldGrid
    solver: SolverSettings
    #: the merged mapping this scenario was parsed from (``base`` and overrides resolved), so
    #: that a stored :class:`~bot_env.record.EpisodeRecord` can rebuild its scenario
    spec: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def n_targets(self) -> int:
        """Number of targets K."""
        return len(self.targets)

    @property
    def total_steps(self) -> int:
        """Prefix (filtering-only) steps plus controlled steps."""
        return self.prefix_steps + self.horizon_steps


def deep_merge(base: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``overrides`` merged in, recursively for mappings (lists are replaced)."""
    out = copy.deepcopy(base)
    for k, v in overrides.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def shipped_scenarios() -> list[str]:
    """Names of the scenario files in ``configs/scenarios``."""
    return sorted(p.stem for p in (config_dir() / "scenarios").glob("*.yaml"))


MAX_BASE_DEPTH = 8  # scenario files may inherit through at most this many ``base`` links


def _is_path(text: str) -> bool:
    """A ``base``/scenario value is a path if it has a YAML suffix or a folder in it."""
    return text.endswith((".yaml", ".yml")) or "/" in text or "\\" in text


def _scenario_path(name_or_path: str | Path, relative_to: Path | None = None) -> Path:
    """The YAML file of a scenario, resolved.

    A path (relative to ``relative_to`` if given, else to the current folder; ``.yaml`` may be
    left out) or the name of a shipped scenario.
    """
    text = str(name_or_path)
    if isinstance(name_or_path, Path) or _is_path(text):
        path = Path(text)
        if relative_to is not None and not path.is_absolute():
            path = relative_to / path
        for candidate in (path, path.with_name(path.name + ".yaml")):
            if candidate.is_file():
                return candidate.resolve()
        raise fail("scenario", text, f"an existing YAML file (looked for {path})")
    path = config_dir() / "scenarios" / f"{text}.yaml"
    if not path.is_file():
        raise fail("scenario", text, f"a shipped scenario {shipped_scenarios()} or a YAML path")
    return path.resolve()


def _read_yaml_mapping(path: Path) -> dict[str, Any]:
    try:
        spec = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise ConfigError(f"scenario: {path} is not valid YAML: {err}") from None
    if not isinstance(spec, dict):
        raise fail("scenario", path.name, "a YAML mapping")
    return spec


def resolve_base(
    spec: dict[str, Any], relative_to: Path | None = None, _chain: tuple[Path, ...] = ()
) -> dict[str, Any]:
    """``spec`` with its ``base`` scenario deep-merged under it (recursively).

    A scenario file may start from another: ``base: scenario3`` (a shipped name) or
    ``base: ../mine.yaml`` (a path, relative to the file that names it) followed by the keys
    that differ. The base is read, its own ``base`` resolved, and ``spec`` (without ``base``)
    merged into it with :func:`deep_merge`: mappings merge key by key, everything else (lists
    included) is replaced. A file that is its own ancestor is an error.
    """
    if "base" not in spec:
        return spec
    base = spec["base"]
    if not isinstance(base, str) or not base:
        raise fail("base", base, "the name of a shipped scenario or a YAML path")
    path = _scenario_path(base, relative_to)
    if path in _chain or len(_chain) > MAX_BASE_DEPTH:
        chain = " -> ".join(p.name for p in (*_chain, path))
        raise fail("base", chain, f"a chain of at most {MAX_BASE_DEPTH} bases without a cycle")
    parent = resolve_base(_read_yaml_mapping(path), path.parent, (*_chain, path))
    return deep_merge(parent, {k: v for k, v in spec.items() if k != "base"})


def read_scenario_dict(name_or_path: str | Path) -> dict[str, Any]:
    """The raw mapping of a shipped scenario (by name) or of a YAML file, ``base`` resolved."""
    path = _scenario_path(name_or_path)
    return resolve_base(_read_yaml_mapping(path), path.parent, (path,))


def load_scenario(
    name_or_path: str | Path | dict[str, Any], overrides: dict[str, Any] | None = None
) -> Scenario:
    """Load, merge overrides into, and validate a scenario."""
    if isinstance(name_or_path, dict):
        spec = resolve_base(dict(name_or_path))
    else:
        spec = read_scenario_dict(name_or_path)
    if overrides:
        spec = deep_merge(spec, overrides)
    return parse_scenario(spec)


def _vector(value: Any, field: str, n: int, max_abs: float | None = None) -> np.ndarray:
    arr = as_float_array(value, field)
    if arr.shape != (n,):
        raise fail(field, value, f"a list of {n} numbers")
    if max_abs is not None:
        for i, x in enumerate(arr.tolist()):
            as_float(x, f"{field}[{i}]", ge=-max_abs, le=max_abs)
    return arr


#: per (x, vx, y, vy) component: the bound on |initial_mean| and on the initial std
_STATE_BOUNDS = (
    (MAX_COORDINATE_M, MAX_POSITION_STD_M, "m"),
    (MAX_TARGET_SPEED_MPS, MAX_VELOCITY_STD_MPS, "m/s"),
    (MAX_COORDINATE_M, MAX_POSITION_STD_M, "m"),
    (MAX_TARGET_SPEED_MPS, MAX_VELOCITY_STD_MPS, "m/s"),
)


def _parse_carrier(spec: Any, ocean: Ocean, field: str = "carrier") -> CarrierConfig:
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
    position = _vector(d["position"], f"{field}.position", 3, max_abs=MAX_COORDINATE_M)
    mans = d.get("manoeuvres") or []
    if not isinstance(mans, list):
        raise fail(f"{field}.manoeuvres", mans, "a list of turns")
    course = NominalCourse(
        speed=as_float(d["speed"], f"{field}.speed", ge=0, le=25, unit="m/s"),
        heading_deg=as_float(d["heading_deg"], f"{field}.heading_deg", ge=-360, le=360, unit="deg"),
        manoeuvres=tuple(
            Manoeuvre.from_dict(m, f"{field}.manoeuvres[{i}]") for i, m in enumerate(mans)
        ),
    )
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
    deepest = min(max_op, ocean.min_depth - bottom)
    if not surface <= position[2] <= deepest:
        raise fail(
            f"{field}.position[2]",
            float(position[2]),
            f"a depth in [{surface:g}, {deepest:g}] m (surface margin to the deepest "
            "allowed depth)",
        )
    return CarrierConfig(
        position=position,
        course=course,
        lattice=ActionLattice.from_dict(d["lattice"], f"{field}.lattice"),
        surface_margin=surface,
        bottom_margin=bottom,
        max_operating_depth=max_op,
        source_level=as_float(
            d["source_level"], f"{field}.source_level", ge=0, le=250, unit="dB re 1 uPa^2 @ 1 m"
        ),
        radiated_frequency=as_float(
            d["radiated_frequency"],
            f"{field}.radiated_frequency",
            ge=MIN_FREQUENCY_HZ,
            le=MAX_FREQUENCY_HZ,
            unit="Hz",
        ),
    )


def _parse_target(spec: Any, ocean: Ocean, dt: float, field: str) -> TargetConfig:
    d = check_keys(
        spec,
        field,
        required=["depth", "initial_mean", "sigma_eps", "tonal_frequency", "source_level"],
        optional=["name", "initial_std", "initial_cov"],
    )
    depth = as_float(d["depth"], f"{field}.depth", gt=0, unit="m")
    if depth >= ocean.min_depth:
        raise fail(f"{field}.depth", depth, f"< the sea floor ({ocean.min_depth:g} m)")
    mean = _vector(d["initial_mean"], f"{field}.initial_mean", 4)
    for i, (x, (bound, _, unit)) in enumerate(zip(mean.tolist(), _STATE_BOUNDS, strict=True)):
        as_float(x, f"{field}.initial_mean[{i}]", ge=-bound, le=bound, unit=unit)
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
        std = _vector(d.get("initial_std", [0.0] * 4), f"{field}.initial_std", 4)
        for i, (x, (_, bound, unit)) in enumerate(zip(std.tolist(), _STATE_BOUNDS, strict=True)):
            as_float(x, f"{field}.initial_std[{i}]", ge=0, le=bound, unit=unit)
        cov = np.diag(std**2)
    name = as_str(d.get("name", field), f"{field}.name")
    return TargetConfig(
        name=name,
        depth=depth,
        initial_mean=mean,
        initial_cov=cov,
        model=NCVTargetModel(
            dt, as_float(d["sigma_eps"], f"{field}.sigma_eps", ge=0, le=1, unit="m/s^2")
        ),
        tonal_frequency=as_float(
            d["tonal_frequency"],
            f"{field}.tonal_frequency",
            ge=MIN_FREQUENCY_HZ,
            le=MAX_FREQUENCY_HZ,
            unit="Hz",
        ),
        source_level=as_float(
            d["source_level"], f"{field}.source_level", ge=0, le=250, unit="dB re 1 uPa^2 @ 1 m"
        ),
    )


def _parse_sonar(spec: Any, field: str = "sonar") -> CarrierSonarConfig:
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


SCENARIO_REQUIRED = (
    "name",
    "ocean",
    "time_step",
    "horizon_steps",
    "area",
    "carrier",
    "targets",
    "sonar",
    "target_sonar",
    "cost",
)
SCENARIO_OPTIONAL = (
    "description",
    "reference",
    "prefix_steps",
    "reward_scale",
    "state_source",
    "tma",
    "fields",
)


def _parse_area(spec: Any) -> dict[str, tuple[float, float]]:
    area = check_keys(spec, "area", required=["x", "y"])
    ranges = {}
    for axis in ("x", "y"):
        lim = _vector(area[axis], f"area.{axis}", 2, max_abs=MAX_COORDINATE_M)
        if lim[0] >= lim[1]:
            raise fail(f"area.{axis}", lim.tolist(), "[min, max] with min < max (m)")
        ranges[axis] = (float(lim[0]), float(lim[1]))
    return ranges


def _check_start_in_area(carrier: CarrierConfig, ranges: dict[str, tuple[float, float]]) -> None:
    for axis, i in (("x", 0), ("y", 1)):
        lo, hi = ranges[axis]
        if not lo <= carrier.position[i] <= hi:
            raise fail(
                f"carrier.position[{i}]",
                float(carrier.position[i]),
                f"inside area.{axis} = [{lo:g}, {hi:g}] m",
            )


def _parse_tma(spec: Any, sonar: CarrierSonarConfig) -> Any:
    """The ``tma`` block (None if absent); measurement noise defaults to the sonar's.

    On top of :class:`~bot_env.tma.TMAConfig`'s own checks, the bounds of :data:`TMA_BOUNDS`
    keep the filter's arithmetic finite (the prior squares its range), and
    :func:`~bot_env.tma.model.check_sigma_spread` bounds ``alpha^2 (5 + kappa)`` away from 0
    (filterpy's sigma-point weights divide by it).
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


def _parse_ocean(spec: Any) -> Ocean:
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


def _parse_fields(spec: Any) -> tuple[FieldGrid, SolverSettings]:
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


def _check_field_costs(
    ocean: Ocean,
    carrier: CarrierConfig,
    targets: tuple[TargetConfig, ...],
    grid: FieldGrid,
    solver: SolverSettings,
) -> None:
    """Refuse fields PyRAM cannot compute here; warn about slow ones.

    One :func:`~bot_env.acoustics.run_estimate.check_field_cost` per frequency: the targets'
    tonals (C^W) and the carrier's radiated frequency (C^S, sources at the targets' depths).
    """
    sources: dict[float, list[str]] = {}
    depths: dict[float, set[float]] = {}
    for i, t in enumerate(targets):
        sources.setdefault(t.tonal_frequency, []).append(f"targets[{i}].tonal_frequency")
        depths.setdefault(t.tonal_frequency, set()).add(t.depth)
    f_c = carrier.radiated_frequency
    sources.setdefault(f_c, []).append("carrier.radiated_frequency")
    depths.setdefault(f_c, set()).update(t.depth for t in targets)
    for freq, names in sources.items():
        n = f"{len(depths[freq])} field(s)"
        if not ocean.is_range_independent and freq == f_c:  # no reciprocity for C^S
            n = "at least one field per carrier depth visited"
        check_field_cost(
            ocean,
            freq,
            grid,
            solver,
            used_by=", ".join(names),
            n_fields=n,
            settings=COST_SETTINGS,
            stacklevel=5,  # the caller of load_scenario, as before the estimate moved
        )


def _check_depth_coverage(
    ocean: Ocean, limits: OperatingLimits, targets: tuple[TargetConfig, ...], grid: FieldGrid
) -> None:
    """The TL grid must reach every depth it is read at (a lookup below it would clip)."""
    covered = min(grid.max_depth, ocean.max_depth)
    if limits.max_depth > covered:
        raise ConfigError(
            f"fields.grid.max_depth: got {grid.max_depth:g} m but the carrier may go down to "
            f"{limits.max_depth:g} m (carrier.max_operating_depth, bottom_margin); allowed: a "
            "grid at least as deep as the carrier's deepest allowed depth"
        )
    if not ocean.is_range_independent:  # C^S then reads fields at the targets' depths
        for i, t in enumerate(targets):
            if t.depth > covered:
                raise fail(
                    f"targets[{i}].depth",
                    t.depth,
                    f"<= fields.grid.max_depth ({covered:g} m) in a range-dependent ocean",
                )


def _check_nominal_course(
    carrier: CarrierConfig,
    limits: OperatingLimits,
    time_step: float,
    prefix_steps: int,
    horizon_steps: int,
) -> None:
    """The nominal course, every move zero, stays inside the limits for the whole mission.

    The carrier's position after step ``t`` is ``s_t + d_t + a_t``; with ``a_t = 0`` this is
    the nominal track the env itself follows (the same displacements as
    :class:`~bot_env.mission.Mission`, summed in the env's order), so every step of a mission
    that passes has at least one feasible move: the zero move, on the nominal track.
    """
    total = prefix_steps + horizon_steps
    d = carrier.course.displacements(total, time_step)
    track = np.add.accumulate(np.vstack([carrier.position[None, :], d]), axis=0)
    inside = limits.feasible(track[1:])
    if inside.all():
        return
    k = int(np.argmin(inside))  # the first step that ends outside
    x, y, _ = track[k + 1].tolist()
    edges = []
    for name, v, (lo, hi) in (("x", x, limits.x_range), ("y", y, limits.y_range)):
        if v < lo:
            edges.append(f"{name} = {v:.6g} m < area.{name}[0] = {lo:g} m")
        elif v > hi:
            edges.append(f"{name} = {v:.6g} m > area.{name}[1] = {hi:g} m")
    if k < prefix_steps:
        when = f"step {k} of the filtering-only prefix (prefix_steps {prefix_steps})"
    else:
        when = f"controlled step {k - prefix_steps} of horizon_steps {horizon_steps}"
    course = carrier.course
    turns = f", {len(course.manoeuvres)} scripted turn(s)" if course.manoeuvres else ""
    raise ConfigError(
        f"carrier: the nominal course (speed {course.speed:g} m/s, heading_deg "
        f"{course.heading_deg:g}{turns}) leaves the area at {when}, t = "
        f"{(k + 1) * time_step:g} s ({'; '.join(edges)}), so no move would be feasible there; "
        "allowed: a course that stays inside the area for the whole mission (fewer "
        "horizon_steps or prefix_steps, a shorter time_step, a lower carrier.speed, another "
        "carrier.heading_deg or carrier.manoeuvres, or a wider area)"
    )


def _parse_cost(spec: Any, n_targets: int) -> CostConfig:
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


def parse_scenario(spec: dict[str, Any]) -> Scenario:
    """Validate a scenario mapping (see the module docstring and ``docs/validation.md``).

    Each value is checked where it is read; then the rules across fields: the carrier starts
    inside the area and its nominal course stays there for the whole mission
    (:func:`_check_nominal_course`), the TL grid covers the depths it is read at, and every
    TL field can be computed within :data:`MAX_FIELD_MEMORY_BYTES` and
    :data:`MAX_FIELD_SECONDS` (a :class:`SlowFieldWarning` above :data:`SLOW_FIELD_SECONDS`).
    """
    d = check_keys(
        spec, "scenario", required=list(SCENARIO_REQUIRED), optional=list(SCENARIO_OPTIONAL)
    )
    name = as_str(d["name"], "name")
    description = d.get("description", "")
    if not isinstance(description, str):
        raise fail("description", description, "a string")
    ocean = _parse_ocean(d["ocean"])
    dt = as_float(d["time_step"], "time_step", gt=0, le=3600, unit="s")
    horizon = as_int(d["horizon_steps"], "horizon_steps", ge=1, le=10_000)
    prefix = as_int(d.get("prefix_steps", 0), "prefix_steps", ge=0, le=10_000)
    ranges = _parse_area(d["area"])
    carrier = _parse_carrier(d["carrier"], ocean)
    _check_start_in_area(carrier, ranges)
    limits = OperatingLimits(
        min_depth=carrier.surface_margin,
        max_depth=min(carrier.max_operating_depth, ocean.min_depth - carrier.bottom_margin),
        x_range=ranges["x"],
        y_range=ranges["y"],
    )
    _check_nominal_course(carrier, limits, dt, prefix, horizon)
    targets_spec = d["targets"]
    if not isinstance(targets_spec, list) or not targets_spec:
        raise fail("targets", targets_spec, "a non-empty list of targets")
    targets = tuple(
        _parse_target(t, ocean, dt, f"targets[{i}]") for i, t in enumerate(targets_spec)
    )
    state_source = as_choice(d.get("state_source", "true"), "state_source", STATE_SOURCES)
    sonar = _parse_sonar(d["sonar"])
    tma = _parse_tma(d.get("tma"), sonar)
    if state_source == "tma" and tma is None:
        raise ConfigError("state_source: got 'tma'; allowed: only with a 'tma' section")
    if tma is not None:  # "auto" priors need a spread in each target's law: checked now
        from bot_env.tma.priors import TargetLaw, check_law

        for t in targets:
            check_law(tma, TargetLaw.from_target(t))
    grid, solver = _parse_fields(d.get("fields", {}))
    _check_depth_coverage(ocean, limits, targets, grid)
    _check_field_costs(ocean, carrier, targets, grid, solver)
    return Scenario(
        name=name,
        description=description,
        ocean=ocean,
        time_step=dt,
        horizon_steps=horizon,
        prefix_steps=prefix,
        x_range=ranges["x"],
        y_range=ranges["y"],
        carrier=carrier,
        targets=targets,
        sonar=sonar,
        target_sonar=PassiveSonar.from_dict(d["target_sonar"], "target_sonar"),
        cost=_parse_cost(d["cost"], len(targets)),
        reward_scale=as_float(
            d.get("reward_scale", 0.01), "reward_scale", gt=0, le=MAX_REWARD_SCALE
        ),
        state_source=state_source,
        tma=tma,
        grid=grid,
        solver=solver,
        spec=to_plain(spec),
    )


def tma_process_noise(scenario: Scenario) -> list[tuple[str, float, bool]]:
    """Per target: (name, the filter's process noise in m/s^2, whether ``tma.sigma_eps`` set it).

    The filter assumes each target's own ``sigma_eps`` unless the scenario overrides it with
    ``tma.sigma_eps`` (a deliberately mismatched filter). Empty without TMA.
    """
    if scenario.tma is None:
        return []
    override = scenario.tma.sigma_eps
    return [
        (t.name, t.model.sigma_eps if override is None else float(override), override is not None)
        for t in scenario.targets
    ]


def describe_scenario(scenario: Scenario) -> str:
    """A one-paragraph summary of a scenario's key numbers (for reports and ``bot`` output)."""
    sc = scenario
    lat = sc.carrier.lattice
    parts = [
        f"{sc.name}: {sc.n_targets} target(s), {sc.horizon_steps} controlled steps of "
        f"{sc.time_step:g} s after {sc.prefix_steps} filtering-only steps",
        f"ocean {sc.ocean.name}",
        f"{lat.n_actions} moves (steps {list(lat.step)} m, half-widths {list(lat.half_width)})",
        f"cost {sc.cost.kind}",
        f"target state: {'known' if sc.state_source == 'true' else 'TMA (UKF)'}",
    ]
    noise = tma_process_noise(sc)
    if noise:
        text = ", ".join(
            f"{name} {value:g} m/s^2" + (" (override: tma.sigma_eps)" if set_ else "")
            for name, value, set_ in noise
        )
        if not any(set_ for _, _, set_ in noise):
            text += " (from the target models)"
        parts.append(f"TMA process noise {text}")
    return "; ".join(parts) + "."
