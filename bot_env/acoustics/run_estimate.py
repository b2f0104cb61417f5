"""PyRAM's run-time estimate: the size, memory and time of a TL field's run, without running it.

:func:`check_field_cost` refuses a field above :data:`MAX_FIELD_MEMORY_BYTES` or
:data:`MAX_FIELD_SECONDS` and warns (:class:`SlowFieldWarning`) above
:data:`SLOW_FIELD_SECONDS`; a scenario is checked field by field when it is loaded
(``docs/validation.md``).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from bot_env.acoustics.pyram_solver import solver_steps
from bot_env.acoustics.settings import FieldGrid, SolverSettings
from bot_env.ocean import Ocean
from bot_env.validation import ConfigError

#: a TL field whose PyRAM run would need more memory than this (bytes) is refused at load
MAX_FIELD_MEMORY_BYTES = 2 * 1024**3
#: ... or more time than this (s, estimated by :func:`field_cost`): a day per field is a mistake
MAX_FIELD_SECONDS = 86_400.0
#: above this estimated time (s) per field, loading warns (:class:`SlowFieldWarning`)
SLOW_FIELD_SECONDS = 60.0
#: PyRAM's cost per range step, depth cell and Pade term (s): measured from the wall times the
#: TL cache records (temperate ocean, default solver: 100 Hz 1.0 s, 300 Hz 9-11 s per field on
#: one quiet core); a busy machine takes two to three times as long
PYRAM_SECONDS_PER_UNIT = 3e-8


class SlowFieldWarning(UserWarning):
    """A scenario's TL fields will take long to compute with PyRAM (unless they are cached)."""


@dataclass(frozen=True)
class FieldCost:
    """What one PyRAM run for a TL field costs (:func:`field_cost`).

    Attributes
    ----------
    frequency : float
        Hz.
    range_step, depth_step : float
        PyRAM's steps (m), from the solver settings in wavelengths and the output grid.
    range_steps : int
        Marching steps over the grid's range.
    depth_cells : int
        Depth points of PyRAM's grid: the water and the absorbing layer below the floor.
    output_cells : int
        Cells of the output grid (depths x ranges).
    memory_bytes : float
        Estimated peak memory: PyRAM's ``(depth_cells, pade_terms)`` complex matrices and
        vectors plus the output grid's float arrays.
    seconds : float
        Estimated run time on one core: ``range_steps x depth_cells x pade_terms x``
        :data:`PYRAM_SECONDS_PER_UNIT`.
    """

    frequency: float
    range_step: float
    depth_step: float
    range_steps: int
    depth_cells: int
    output_cells: int
    memory_bytes: float
    seconds: float


def field_cost(
    ocean: Ocean, frequency: float, grid: FieldGrid, solver: SolverSettings
) -> FieldCost:
    """The size, memory and time of the PyRAM run of one field, without running it.

    The steps of :func:`~bot_env.acoustics.pyram_solver.solver_steps` and PyRAM's own depth
    grid: down to the deepest sound-speed point plus ``absorbing_layer_wavelengths``
    wavelengths of PyRAM's reference speed (the profile's mean).
    """
    dr, dz = solver_steps(frequency, grid, solver)
    speeds = np.asarray(ocean.sound_speed.speeds, dtype=float)
    wavelength = float(speeds.mean()) / frequency
    z_bottom = max(float(np.max(ocean.sound_speed.depths)), float(ocean.max_depth))
    depth_cells = math.floor((z_bottom + solver.absorbing_layer_wavelengths * wavelength) / dz) + 1
    n_z = math.floor(min(grid.max_depth, ocean.max_depth) / grid.depth_step + 1e-9) + 1
    n_r = math.floor(grid.max_range / grid.range_step + 1e-9) + 1
    r_end = (n_r - 1) * grid.range_step + 0.5 * grid.range_step
    range_steps = max(round((r_end + dr) / dr) - 1, 1)
    pade = int(solver.pade_terms)
    # PyRAM: 6 (nz, np) complex matrices, 4 complex and 6 real vectors; the marching loop's
    # pressure, intensity and bins; the output: about 8 float arrays of the grid's size
    per_depth = 16 * (6 * pade + 4) + 8 * 6 + 48
    memory = float(depth_cells) * per_depth + 64.0 * n_z * n_r
    seconds = float(range_steps) * depth_cells * pade * PYRAM_SECONDS_PER_UNIT
    return FieldCost(
        frequency=float(frequency),
        range_step=dr,
        depth_step=dz,
        range_steps=int(range_steps),
        depth_cells=int(depth_cells),
        output_cells=int(n_z * n_r),
        memory_bytes=memory,
        seconds=seconds,
    )


def human_seconds(s: float) -> str:
    """A duration in s, min or h, whichever reads best (``"45 s"``, ``"12 min"``, ``"2.5 h"``)."""
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.0f} min"
    return f"{s / 3600:.1f} h"


def _run_description(cost: FieldCost, frequency: float, used_by: str, pade_terms: int) -> str:
    """What a field's run is, for the messages."""
    return (
        f"a PyRAM field at {frequency:g} Hz ({used_by}) on {cost.depth_cells} depth "
        f"cells of {cost.depth_step:.3g} m x {cost.range_steps} range steps of "
        f"{cost.range_step:.3g} m x {pade_terms} Pade terms, output "
        f"{cost.output_cells} cells"
    )


def _refuse_costly(cost: FieldCost, what: str, settings: str) -> None:
    """Raise a :class:`ConfigError` if the run exceeds the memory or time limit."""
    if cost.memory_bytes > MAX_FIELD_MEMORY_BYTES:
        raise ConfigError(
            f"fields: {what} needs about {cost.memory_bytes / 2**30:.3g} GiB; allowed: at "
            f"most {MAX_FIELD_MEMORY_BYTES / 2**30:g} GiB per field (change the frequency "
            f"or {settings})"
        )
    if cost.seconds > MAX_FIELD_SECONDS:
        raise ConfigError(
            f"fields: {what} would take about {human_seconds(cost.seconds)} per field; "
            f"allowed: at most {human_seconds(MAX_FIELD_SECONDS)} (change the frequency "
            f"or {settings})"
        )


def check_field_cost(
    ocean: Ocean,
    frequency: float,
    grid: FieldGrid,
    solver: SolverSettings,
    *,
    used_by: str,
    n_fields: str,
    settings: str,
    stacklevel: int = 2,
) -> FieldCost:
    """Refuse a field PyRAM cannot compute here, warn about a slow one; return its cost.

    Parameters
    ----------
    ocean, frequency, grid, solver
        The field's run, as for :func:`field_cost`.
    used_by : str
        What needs fields at this frequency (``"targets[0].tonal_frequency"``), for messages.
    n_fields : str
        How many fields of this frequency are needed (``"2 field(s)"``), for the warning.
    settings : str
        The settings that change the cost, named in the refusals.
    stacklevel : int
        The warning's stack level: 2 is the caller of this function.

    Raises
    ------
    ConfigError
        If the run would need more than :data:`MAX_FIELD_MEMORY_BYTES` or take more than
        :data:`MAX_FIELD_SECONDS`.
    """
    cost = field_cost(ocean, frequency, grid, solver)
    what = _run_description(cost, frequency, used_by, solver.pade_terms)
    _refuse_costly(cost, what, settings)
    if cost.seconds > SLOW_FIELD_SECONDS:
        warnings.warn(
            f"fields: {what}: an estimated {human_seconds(cost.seconds)} per field on one "
            f"core, {n_fields} at this frequency, unless already in the TL cache "
            f"(about {cost.memory_bytes / 2**20:.0f} MiB each)",
            SlowFieldWarning,
            stacklevel=stacklevel,
        )
    return cost
