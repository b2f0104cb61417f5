"""Loading a scenario: YAML files, ``base`` inheritance, overrides, and the parse into a Scenario.

:func:`load_scenario` reads a shipped scenario (by name), a YAML file or a mapping, resolves
its ``base`` chain (:func:`resolve_base`), deep-merges the overrides (:func:`deep_merge`) and
validates the result with :func:`parse_scenario`: each section by its parser
(:mod:`bot_env.scenario.sections`), then the rules across sections
(:mod:`bot_env.scenario.checks`).
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import yaml

from bot_env.acoustics.sonar import PassiveSonar
from bot_env.paths import config_dir
from bot_env.scenario.bounds import MAX_REWARD_SCALE, MAX_TIME_STEP_S, MIN_TIME_STEP_S
from bot_env.scenario.checks import (
    check_depth_coverage,
    check_field_costs,
    check_nominal_course,
    check_start_in_area,
)
from bot_env.scenario.config import CarrierSonarConfig, Scenario, TargetConfig, operating_limits
from bot_env.scenario.sections import (
    parse_area,
    parse_carrier,
    parse_cost,
    parse_fields,
    parse_ocean,
    parse_sonar,
    parse_targets,
    parse_tma,
)
from bot_env.validation import (
    ConfigError,
    as_choice,
    as_float,
    as_int,
    as_str,
    check_keys,
    fail,
    to_plain,
)

#: where the observed target state comes from: the truth, or the carrier's TMA filter
STATE_SOURCES = ("true", "tma")
#: the top-level keys of a scenario mapping: required, then optional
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
    """The YAML file of a shipped scenario's name or of a path (``.yaml`` may be left out).

    A relative path is relative to ``relative_to`` if given, else to the current folder.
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
    """``spec`` (without ``base``) :func:`deep_merge`-d into its ``base`` scenario, recursively.

    ``base: scenario3`` names a shipped scenario, ``base: ../mine.yaml`` a file (relative to
    the file that names it). A file that is its own ancestor is an error.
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


def parse_scenario(spec: dict[str, Any]) -> Scenario:
    """Validate a scenario mapping (see the module docstring and ``docs/validation.md``)."""
    d = check_keys(
        spec, "scenario", required=list(SCENARIO_REQUIRED), optional=list(SCENARIO_OPTIONAL)
    )
    name = as_str(d["name"], "name")
    description = d.get("description", "")
    if not isinstance(description, str):
        raise fail("description", description, "a string")
    ocean = parse_ocean(d["ocean"])
    dt = as_float(d["time_step"], "time_step", ge=MIN_TIME_STEP_S, le=MAX_TIME_STEP_S, unit="s")
    horizon = as_int(d["horizon_steps"], "horizon_steps", ge=1, le=10_000)
    prefix = as_int(d.get("prefix_steps", 0), "prefix_steps", ge=0, le=10_000)
    ranges = parse_area(d["area"])
    carrier = parse_carrier(d["carrier"], ocean)
    check_start_in_area(carrier, ranges)
    limits = operating_limits(carrier, ocean, ranges["x"], ranges["y"])
    check_nominal_course(carrier, limits, dt, prefix, horizon)
    targets = parse_targets(d["targets"], ocean, dt)
    state_source, sonar, tma = _parse_tracking(d, targets)
    grid, solver = parse_fields(d.get("fields", {}))
    check_depth_coverage(ocean, limits, targets, grid)
    check_field_costs(ocean, carrier, targets, grid, solver)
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
        cost=parse_cost(d["cost"], len(targets)),
        reward_scale=as_float(
            d.get("reward_scale", 0.01), "reward_scale", gt=0, le=MAX_REWARD_SCALE
        ),
        state_source=state_source,
        tma=tma,
        grid=grid,
        solver=solver,
        spec=to_plain(spec),
    )


def _parse_tracking(
    d: dict[str, Any], targets: tuple[TargetConfig, ...]
) -> tuple[str, CarrierSonarConfig, Any]:
    """(state_source, sonar, tma): what the carrier knows of the targets and how it hears them."""
    state_source = as_choice(d.get("state_source", "true"), "state_source", STATE_SOURCES)
    sonar = parse_sonar(d["sonar"])
    tma = parse_tma(d.get("tma"), sonar)
    if state_source == "tma" and tma is None:
        raise ConfigError("state_source: got 'tma'; allowed: only with a 'tma' section")
    if tma is not None:  # "auto" priors need a spread in each target's law: checked now
        from bot_env.tma.priors import TargetLaw, check_law

        for t in targets:
            check_law(tma, TargetLaw.from_target(t))
    return state_source, sonar, tma
