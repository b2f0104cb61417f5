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

from bot_env.acoustics.settings import FieldGrid, SolverSettings
from bot_env.acoustics.sonar import PassiveSonar
from bot_env.costs import CostConfig
from bot_env.models.carrier import ActionLattice, Manoeuvre, NominalCourse
from bot_env.models.targets import NCVTargetModel
from bot_env.ocean import Ocean, load_ocean
from bot_env.paths import config_dir
from bot_env.validation import (
    ConfigError,
    as_choice,
    as_float,
    as_float_array,
    as_int,
    check_keys,
    fail,
    to_plain,
)

STATE_SOURCES = ("true", "tma")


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


def _vector(value: Any, field: str, n: int) -> np.ndarray:
    arr = as_float_array(value, field)
    if arr.shape != (n,):
        raise fail(field, value, f"a list of {n} numbers")
    return arr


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
    position = _vector(d["position"], f"{field}.position", 3)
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
            d["radiated_frequency"], f"{field}.radiated_frequency", gt=0, le=20_000, unit="Hz"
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
    if "initial_std" in d and "initial_cov" in d:
        raise ConfigError(f"{field}: give at most one of 'initial_std' and 'initial_cov'")
    if "initial_cov" in d:
        cov = as_float_array(d["initial_cov"], f"{field}.initial_cov", ndim=2)
        if cov.shape != (4, 4) or not np.allclose(cov, cov.T):
            raise fail(f"{field}.initial_cov", d["initial_cov"], "a symmetric 4x4 matrix")
        if np.linalg.eigvalsh(cov).min() < -1e-9:
            raise fail(f"{field}.initial_cov", d["initial_cov"], "a positive semi-definite matrix")
    else:
        std = _vector(d.get("initial_std", [0.0] * 4), f"{field}.initial_std", 4)
        if np.any(std < 0):
            raise fail(f"{field}.initial_std", std.tolist(), "standard deviations >= 0")
        cov = np.diag(std**2)
    name = d.get("name", field)
    if not isinstance(name, str):
        raise fail(f"{field}.name", name, "a string")
    return TargetConfig(
        name=name,
        depth=depth,
        initial_mean=mean,
        initial_cov=cov,
        model=NCVTargetModel(
            dt, as_float(d["sigma_eps"], f"{field}.sigma_eps", ge=0, le=1, unit="m/s^2")
        ),
        tonal_frequency=as_float(
            d["tonal_frequency"], f"{field}.tonal_frequency", gt=0, le=20_000, unit="Hz"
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
        lim = _vector(area[axis], f"area.{axis}", 2)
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
    """The ``tma`` block (None if absent); measurement noise defaults to the sonar's."""
    if spec is None:
        return None
    from bot_env.tma import TMAConfig

    if not isinstance(spec, dict):
        raise fail("tma", spec, "a mapping of TMA settings (see bot_env/tma/config.py)")
    tma_spec = {
        "bearing_std_deg": sonar.bearing_std_deg,
        "frequency_std_hz": sonar.frequency_std_hz,
        **spec,
    }
    return TMAConfig.from_dict(tma_spec, "tma")


def parse_scenario(spec: dict[str, Any]) -> Scenario:
    """Validate a scenario mapping (see the module docstring)."""
    d = check_keys(
        spec, "scenario", required=list(SCENARIO_REQUIRED), optional=list(SCENARIO_OPTIONAL)
    )
    ocean_spec = d["ocean"]
    ocean = (
        Ocean.from_dict(ocean_spec, "ocean")
        if isinstance(ocean_spec, dict)
        else load_ocean(ocean_spec)
    )
    dt = as_float(d["time_step"], "time_step", gt=0, le=3600, unit="s")
    ranges = _parse_area(d["area"])
    carrier = _parse_carrier(d["carrier"], ocean)
    _check_start_in_area(carrier, ranges)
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
    fields_spec = check_keys(d.get("fields", {}), "fields", optional=["grid", "solver"])
    return Scenario(
        name=str(d["name"]),
        description=str(d.get("description", "")),
        ocean=ocean,
        time_step=dt,
        horizon_steps=as_int(d["horizon_steps"], "horizon_steps", ge=1, le=10_000),
        prefix_steps=as_int(d.get("prefix_steps", 0), "prefix_steps", ge=0, le=10_000),
        x_range=ranges["x"],
        y_range=ranges["y"],
        carrier=carrier,
        targets=targets,
        sonar=sonar,
        target_sonar=PassiveSonar.from_dict(d["target_sonar"], "target_sonar"),
        cost=CostConfig.from_dict(d["cost"], len(targets)),
        reward_scale=as_float(d.get("reward_scale", 0.01), "reward_scale", gt=0),
        state_source=state_source,
        tma=tma,
        grid=FieldGrid.from_dict(fields_spec.get("grid", {}), "fields.grid"),
        solver=SolverSettings.from_dict(fields_spec.get("solver", {}), "fields.solver"),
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
