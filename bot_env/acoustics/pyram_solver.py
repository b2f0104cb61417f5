"""Transmission-loss fields computed by PyRAM (Collins' RAM parabolic-equation code).

The propagation itself is PyRAM's: its self-starter, its Pade propagator (``matrc``/``solve``)
and its range updates (``updat``). What this module adds is how the marching field is turned
into a *planning* field:

* **Cell averaging.** PyRAM's ``run()`` point-samples the field on its output grid, so
  interference nulls land on coarse cells at random (measured: 3 dB mean, 10 dB p95 against
  cell averages). We drive PyRAM's own marching loop step by step and average the intensity
  ``|p|^2 / r`` over every output cell instead (``SolverSettings.cell_average``). The
  point-sampled mode reproduces ``PyRAM.run()`` exactly;
  ``tests/bot_env/acoustics/test_pyram_solver.py`` proves it.
* **Near-field cone.** The wide-angle PE is valid to about 65-70 deg from horizontal; steeper
  cells (and the range-0 column) are replaced by spherical spreading ``20 log10 R``.
* **Volume absorption** (Thorp), which PyRAM does not model, is added as ``alpha * r``.
* **Validation.** Every field is checked (finite, no loss below -1 dB) before it is returned;
  a "Laguerre method not converging" failure is retried once with a 10% shorter range step.

PyRAM is imported lazily: its numba functions compile at import (about 2 s per process).
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Iterator
from dataclasses import replace
from importlib import metadata as importlib_metadata
from typing import Any

import numpy as np

from bot_env.acoustics.field import TLField
from bot_env.acoustics.settings import FieldGrid, SolverSettings
from bot_env.ocean.ocean import Ocean, absorption_db_per_m
from bot_env.validation import ConfigError, as_float, fail

REFERENCE_SPEED = 1500.0  # m/s, defines the wavelength used for dr/dz (as PyRAM does)
FIELD_ALGORITHM_VERSION = 2  # bump when the post-processing changes (invalidates the cache)
MIN_PLAUSIBLE_TL = -1.0  # dB; below this a field is rejected (PyRAM once returned -1000 dB)


class FieldComputationError(RuntimeError):
    """PyRAM failed, or returned a field that does not pass validation."""


def pyram_version() -> str:
    """Installed PyRAM version string."""
    try:
        return importlib_metadata.version("pyram")
    except importlib_metadata.PackageNotFoundError:  # pragma: no cover - dependency missing
        return "unknown"


def check_field_request(ocean: Ocean, frequency: float, source_depth: float) -> tuple[float, float]:
    """Validate a frequency and source depth against the ocean; returns them as floats.

    Raises
    ------
    ConfigError
        For a non-positive frequency, or a source not strictly inside the water column.
    """
    f = as_float(frequency, "frequency", gt=0, le=20_000, unit="Hz")
    floor = float(ocean.water_depth(0.0))
    zs = as_float(source_depth, "source_depth", gt=0, unit="m")
    if zs >= floor:
        raise fail("source_depth", zs, f"> 0 and < the sea floor at the source ({floor:g} m)")
    return f, zs


def _pyram_inputs(ocean: Ocean) -> dict[str, np.ndarray]:
    """PyRAM's environment arrays for a range-independent water column and a half-space."""
    ssp = ocean.sound_speed
    seabed = ocean.seabed
    return {
        "z_ss": ssp.depths.astype(float).copy(),
        "rp_ss": np.array([0.0]),
        "cw": ssp.speeds.astype(float).reshape(-1, 1).copy(),
        # PyRAM adds the deepest water depth to z_sb in place on every run: always a fresh copy.
        "z_sb": np.array([0.0]),
        "rp_sb": np.array([0.0]),
        "cb": np.array([[seabed.sound_speed]]),
        "rhob": np.array([[seabed.density]]),
        "attn": np.array([[seabed.attenuation]]),
        "rbzb": ocean.bathymetry.astype(float).copy(),
    }


def compute_field(
    ocean: Ocean,
    frequency: float,
    source_depth: float,
    grid: FieldGrid | None = None,
    settings: SolverSettings | None = None,
) -> TLField:
    """Compute the transmission-loss field of a point source with PyRAM.

    Parameters
    ----------
    ocean : Ocean
        The environment.
    frequency : float
        Source frequency (Hz).
    source_depth : float
        Source depth (m), strictly inside the water column.
    grid : FieldGrid, optional
        Output grid (default ``FieldGrid()``: 0-40 km every 50 m, 0-1000 m every 5 m).
    settings : SolverSettings, optional
        Solver and post-processing settings (default ``SolverSettings()``).

    Returns
    -------
    TLField
        Loss in dB on ``grid`` (depths stop at the deepest sea floor if it is shallower).

    Raises
    ------
    ConfigError
        For invalid inputs.
    FieldComputationError
        If PyRAM fails twice or the field is not plausible.
    """
    grid = grid or FieldGrid()
    settings = settings or SolverSettings()
    frequency, source_depth = check_field_request(ocean, frequency, source_depth)
    t0 = time.perf_counter()
    values, ranges, depths, used = _run_with_retry(ocean, frequency, source_depth, grid, settings)
    alpha = absorption_db_per_m(ocean.volume_absorption, frequency)
    values = values + alpha * ranges[None, :]
    _validate(values, ocean, frequency, source_depth)
    return TLField(
        ranges=ranges,
        depths=depths,
        values=values,
        source_depth=source_depth,
        frequency=frequency,
        absorption_db_per_m=alpha,
        metadata=_provenance(ocean, frequency, grid, settings, used, t0),
    )


def _provenance(
    ocean: Ocean,
    frequency: float,
    grid: FieldGrid,
    settings: SolverSettings,
    used: SolverSettings,
    t0: float,
) -> dict[str, Any]:
    """A field's metadata: what computed it and how long since ``t0`` (``perf_counter``)."""
    return {
        "ocean": ocean.name,
        "ocean_key": ocean.key(),
        "grid": grid.to_dict(),
        "settings_requested": settings.to_dict(),
        "settings_used": used.to_dict(),
        "solver_steps_m": list(solver_steps(frequency, grid, used)),
        "pyram_version": pyram_version(),
        "algorithm_version": FIELD_ALGORITHM_VERSION,
        "wall_time_s": time.perf_counter() - t0,
    }


def _run_with_retry(
    ocean: Ocean, frequency: float, source_depth: float, grid: FieldGrid, settings: SolverSettings
) -> tuple[np.ndarray, np.ndarray, np.ndarray, SolverSettings]:
    """:func:`_run` and its settings; retried (warning) with a 10% shorter dr if Laguerre fails."""
    try:
        return (*_run(ocean, frequency, source_depth, grid, settings), settings)
    except ConfigError:
        raise
    except ValueError as err:
        if "Laguerre" not in str(err):
            raise FieldComputationError(f"PyRAM failed: {err}") from err
        used = replace(settings, dr_wavelengths=0.9 * settings.dr_wavelengths)
        warnings.warn(
            f"PyRAM: {err} (f={frequency:g} Hz, dr={settings.dr_wavelengths:g} wavelengths, "
            f"np={settings.pade_terms}); retrying with dr={used.dr_wavelengths:g} wavelengths",
            RuntimeWarning,
            stacklevel=3,  # the caller of compute_field
        )
        try:
            return (*_run(ocean, frequency, source_depth, grid, used), used)
        except ValueError as err2:
            raise FieldComputationError(
                f"PyRAM failed twice ({err2}); try other solver.dr_wavelengths / pade_terms"
            ) from err2


def _validate(values: np.ndarray, ocean: Ocean, frequency: float, source_depth: float) -> None:
    where = f"(ocean {ocean.name!r}, f={frequency:g} Hz, source {source_depth:g} m)"
    if not np.isfinite(values).all():
        raise FieldComputationError(f"PyRAM returned non-finite transmission loss {where}")
    low = float(values.min())
    if low < MIN_PLAUSIBLE_TL:
        raise FieldComputationError(
            f"PyRAM returned an implausible loss of {low:.1f} dB {where}; "
            f"allowed: >= {MIN_PLAUSIBLE_TL} dB"
        )


def solver_steps(
    frequency: float, grid: FieldGrid, settings: SolverSettings
) -> tuple[float, float]:
    """PyRAM's range and depth steps (m); with ``cell_average`` never coarser than the grid."""
    wavelength = REFERENCE_SPEED / frequency
    dr = settings.dr_wavelengths * wavelength
    dz = settings.dz_wavelengths * wavelength
    if settings.cell_average:
        dr = min(dr, grid.range_step)
        dz = min(dz, 0.5 * grid.depth_step)
    return dr, dz


def _output_grid(ocean: Ocean, grid: FieldGrid) -> tuple[np.ndarray, np.ndarray, float]:
    """Depths (m), ranges (m) of the output cells, and the deepest output depth (m)."""
    zmax_out = min(grid.max_depth, ocean.max_depth)
    n_z = int(np.floor(zmax_out / grid.depth_step + 1e-9)) + 1
    n_r = int(np.floor(grid.max_range / grid.range_step + 1e-9)) + 1
    return np.arange(n_z) * grid.depth_step, np.arange(n_r) * grid.range_step, zmax_out


def _pyram_model(
    ocean: Ocean,
    frequency: float,
    source_depth: float,
    settings: SolverSettings,
    steps: tuple[float, float],
    r_end: float,
    zmax_out: float,
) -> Any:
    """A set-up PyRAM model (self-starter at r = dr) whose marching we drive ourselves."""
    from pyram.PyRAM import PyRAM  # lazy: numba compiles at import

    dr, dz = steps
    model = PyRAM(
        frequency,
        source_depth,
        source_depth,
        **_pyram_inputs(ocean),
        np=settings.pade_terms,
        ns=settings.stability_terms,
        lyrw=settings.absorbing_layer_wavelengths,
        dr=dr,
        dz=dz,
        rmax=r_end + dr,
        zmplt=zmax_out,
        ndr=10**9,  # we read the marching field: PyRAM's own output arrays stay empty
        ndz=10**9,
    )
    model.setup()  # self-starter: the field at r = dr
    return model


def _march(model: Any, n_steps: int, dr: float, pade_terms: int) -> Iterator[tuple[int, float]]:
    """Step PyRAM's marching solution over range (step ``dr``, m): yields (step, range in m).

    ``pade_terms`` is the model's ``np``, which PyRAM keeps only in the private ``model._np``.
    """
    from pyram.solve import solve

    r = dr
    for step in range(n_steps + 1):
        if step > 0:
            model.updat()
            arrays = (model.u, model.v, model.s1, model.s2, model.s3, model.r1, model.r2, model.r3)
            solve(*arrays, model.iz, model.nz, pade_terms)
            r = (step + 1) * dr
        yield step, r


def _run(
    ocean: Ocean, frequency: float, source_depth: float, grid: FieldGrid, settings: SolverSettings
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """March PyRAM over range and reduce its field to the output grid (no absorption)."""
    dr, dz = solver_steps(frequency, grid, settings)
    depths, ranges, zmax_out = _output_grid(ocean, grid)
    n_z, n_r = depths.size, ranges.size
    r_end = ranges[-1] + 0.5 * grid.range_step  # the last cell's far edge
    model = _pyram_model(ocean, frequency, source_depth, settings, (dr, dz), r_end, zmax_out)
    n_steps = int(np.round((r_end + dr) / dr)) - 1

    # Depth index j of the solver grid is the depth j * dz (PyRAM's outpt convention).
    j_max = min(int(np.floor((zmax_out + 0.5 * grid.depth_step) / dz)), model.nz)
    j = np.arange(j_max + 1)
    depth_bin = np.clip(np.rint(j * dz / grid.depth_step).astype(np.intp), 0, n_z - 1)
    depth_count = np.bincount(depth_bin, minlength=n_z).astype(float)
    point_rows = np.rint(depths / dz).astype(np.intp).clip(0, j_max)
    point_step = {int(np.rint(r / dr)): n for n, r in enumerate(ranges) if r > 0}

    acc = np.zeros((n_z, n_r))
    count = np.zeros(n_r)
    for step, r in _march(model, n_steps, dr, settings.pade_terms):
        pressure = model.u[: j_max + 1] * model.f3[: j_max + 1]  # without 1/sqrt(r)
        intensity = (pressure.real**2 + pressure.imag**2) / r
        if settings.cell_average:
            n = int(np.rint(r / grid.range_step))
            if n < n_r:
                acc[:, n] += np.bincount(depth_bin, weights=intensity, minlength=n_z) / depth_count
                count[n] += 1
        else:
            m = point_step.get(step + 1)
            if m is not None:
                acc[:, m] = intensity[point_rows]
                count[m] = 1
    filled = count > 0
    acc[:, filled] /= count[filled]
    with np.errstate(divide="ignore"):
        values = -10.0 * np.log10(acc + 1e-40)
    _patch_near_field(values, ranges, depths, source_depth, settings.near_field_cone_deg, filled)
    return values, ranges, depths


def _patch_near_field(
    values: np.ndarray,
    ranges: np.ndarray,
    depths: np.ndarray,
    source_depth: float,
    cone_deg: float,
    filled: np.ndarray,
) -> None:
    """Give spherical spreading to the cells outside the PE's angular validity (and unfilled)."""
    rr, zz = np.meshgrid(ranges, depths)
    dzs = np.abs(zz - source_depth)
    steep = np.degrees(np.arctan2(dzs, rr)) > cone_deg
    steep |= ~filled[None, :] | (rr == 0.0)
    slant = np.maximum(np.hypot(rr, dzs), 1.0)
    values[steep] = 20.0 * np.log10(slant[steep])
