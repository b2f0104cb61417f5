"""The rules across a scenario's sections, checked once every section is parsed.

The carrier starts inside the area and its nominal course stays there for the whole mission
(so every step has a feasible move), the TL grid covers every depth it is read at, and every
TL field PyRAM would compute fits in memory and time (PyRAM's run-time estimate,
:mod:`bot_env.acoustics.run_estimate`).
"""

from __future__ import annotations

import numpy as np

from bot_env.acoustics.run_estimate import check_field_cost
from bot_env.acoustics.settings import FieldGrid, SolverSettings
from bot_env.models.carrier import OperatingLimits
from bot_env.ocean import Ocean
from bot_env.scenario.config import CarrierConfig, TargetConfig
from bot_env.validation import ConfigError, fail

#: the settings a field's PyRAM cost depends on, named when a field is refused
COST_SETTINGS = (
    "fields.solver.dz_wavelengths, fields.solver.dr_wavelengths, "
    "fields.solver.absorbing_layer_wavelengths, fields.solver.pade_terms, "
    "fields.grid.range_step, fields.grid.depth_step, fields.grid.max_range"
)


def check_start_in_area(carrier: CarrierConfig, ranges: dict[str, tuple[float, float]]) -> None:
    """The carrier's start (x, y) is inside the area (``ranges``: the parsed ``area``)."""
    for axis, i in (("x", 0), ("y", 1)):
        lo, hi = ranges[axis]
        if not lo <= carrier.position[i] <= hi:
            raise fail(
                f"carrier.position[{i}]",
                float(carrier.position[i]),
                f"inside area.{axis} = [{lo:g}, {hi:g}] m",
            )


def check_nominal_course(
    carrier: CarrierConfig,
    limits: OperatingLimits,
    time_step: float,
    prefix_steps: int,
    horizon_steps: int,
) -> None:
    """The nominal course (every move zero) stays inside the limits for the whole mission.

    That track (``s_t + d_t``, summed in the env's order) is the env's own, so every step of a
    mission that passes has at least one feasible move: the zero move.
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


def check_depth_coverage(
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


def check_field_costs(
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
            stacklevel=5,  # the caller of load_scenario (or of parse_scenario)
        )
