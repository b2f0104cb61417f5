"""PyRAM's fields against an independent full-wave reference (wavenumber integration).

For each ocean, frequency and source depth, computes the reference once
(``bot_env.acoustics.reference``: a fast-field solution that keeps the leaky, bottom-bouncing
spectrum) and the PyRAM field at each settings variant, both on the planning grid (every 50 m
in range, 0-1000 m every 5 m; the reference averaged over each 5 m depth cell as the PyRAM
fields are), smooths both over 1 km in range (intensity mean) and prints, per depth band and
range band, the mean and max of |TL_PE - TL_ref| and the mean signed difference (positive: the
PE is too lossy), with the CPU time of each field (``time.process_time``; on a machine shared
with other jobs the wall time is longer).

    python benchmarks/pe_reference.py                                  # the table of the docs
    python benchmarks/pe_reference.py --ocean munk --frequency 300 --variants default dr1
    python benchmarks/pe_reference.py --json out/pe_reference.json

Variants (``--variants``, PyRAM settings relative to ``SolverSettings()``): see ``VARIANTS``.
The temperate ocean is always run with the production settings only (``default``).
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np
from common import write_json  # benchmarks/common.py: {"meta", "rows"} JSON

from bot_env.acoustics.pyram_solver import compute_field
from bot_env.acoustics.reference import ReferenceSettings, range_smoothed_tl, reference_field
from bot_env.acoustics.settings import FieldGrid, SolverSettings
from bot_env.ocean import load_ocean

VARIANTS: dict[str, dict[str, Any]] = {
    "default": {},
    "ns0": {"stability_terms": 0},
    "np12": {"pade_terms": 12},
    "dr2": {"dr_wavelengths": 2.0},
    "dr1.5": {"dr_wavelengths": 1.5},
    "dr1": {"dr_wavelengths": 1.0},
    "dr2_np10": {"dr_wavelengths": 2.0, "pade_terms": 10},
    "dr2_np12": {"dr_wavelengths": 2.0, "pade_terms": 12},
    "dr1.5_np12": {"dr_wavelengths": 1.5, "pade_terms": 12},
    "dr0.5": {"dr_wavelengths": 0.5},
}
DEPTH_BANDS = ((0.0, 100.0), (100.0, 300.0), (300.0, 1000.0))  # m, (lo, hi]
RANGE_BANDS = ((1000.0, 5000.0), (5000.0, 10000.0), (10000.0, 20000.0))  # m, [lo, hi]
SMOOTHING_M = 1000.0
#: the reference at a finer discretisation, for --check-reference
FINE_REFERENCE = ReferenceSettings(
    points_per_wavelength=25.0, range_period_factor=6.0, k_max_factor=2.0
)


def band_stats(
    pe: np.ndarray, ref: np.ndarray, ranges: np.ndarray, depths: np.ndarray
) -> list[dict[str, Any]]:
    """Mean / max |difference| and mean signed difference (dB) of smoothed TL per band.

    ``pe`` and ``ref`` have shape (Z, R) on ``depths`` (Z,) and ``ranges`` (R,); the surface
    row (depth 0) is left out of every band.
    """
    a = range_smoothed_tl(pe, ranges, SMOOTHING_M)
    b = range_smoothed_tl(ref, ranges, SMOOTHING_M)
    out = []
    for z_lo, z_hi in DEPTH_BANDS:
        for r_lo, r_hi in RANGE_BANDS:
            sel = np.ix_((depths > z_lo) & (depths <= z_hi), (ranges >= r_lo) & (ranges <= r_hi))
            d = (a - b)[sel]
            if d.size == 0:
                continue
            out.append(
                dict(
                    depth_band_m=[z_lo, z_hi],
                    range_band_m=[r_lo, r_hi],
                    mean_abs_db=float(np.abs(d).mean()),
                    max_abs_db=float(np.abs(d).max()),
                    mean_signed_db=float(d.mean()),
                )
            )
    return out


def propagator_loss_db(
    ocean_name: str, frequency: float, settings: SolverSettings, angles_deg: np.ndarray
) -> tuple[np.ndarray, float, float]:
    """Loss (dB per 10 km of range) PyRAM's Pade propagator puts on a plane wave, by angle.

    A wave at angle ``theta`` from horizontal in a medium at PyRAM's reference speed ``c0`` has
    ``X = -sin^2 theta``; one range step multiplies it by
    ``R(X) = prod_j (1 + pd1_j X) / (1 + pd2_j X)`` (PyRAM's ``epade`` coefficients), where the
    exact one-way propagator has ``|exp(i k0 dr (sqrt(1 + X) - 1))| = 1``. Returns
    ``-20 log10 |R| * 10 km / dr`` of shape ``angles_deg.shape``, ``c0`` (m/s) and ``dr`` (m).
    """
    from bot_env.acoustics import pyram_solver

    grid = FieldGrid(max_range=1000.0)
    steps = pyram_solver.solver_steps(frequency, grid, settings)
    ocean = load_ocean(ocean_name)
    zs = 0.5 * float(ocean.water_depth(0.0))
    model = pyram_solver._pyram_model(ocean, frequency, zs, settings, steps, 1000.0, 100.0)
    model.epade()  # the propagator's coefficients (the self-starter left the starter's)
    x = -(np.sin(np.radians(angles_deg)) ** 2)
    r = np.ones(x.shape, dtype=complex)
    for j in range(model._np):
        r *= (1 + model.pd1[j] * x) / (1 + model.pd2[j] * x)
    return -20.0 * np.log10(np.abs(r)) * 10_000.0 / model._dr, float(model._c0), model._dr


def print_propagator(args: argparse.Namespace) -> list[dict[str, Any]]:
    """The ``--part propagator`` table: Pade damping by angle for each variant."""
    angles = np.arange(40.0, 91.0, 5.0)
    rows = []
    print("PyRAM propagator loss on a plane wave, dB per 10 km of range, by angle (deg) at c0")
    print(
        f"{'ocean':9s} {'f':>4s} {'variant':10s} {'dr m':>5s}"
        + "".join(f"{a:7.0f}" for a in angles)
    )
    for name in args.ocean:
        for f in args.frequency:
            for variant in args.variants:
                loss, c0, dr = propagator_loss_db(
                    name, f, SolverSettings(**VARIANTS[variant]), angles
                )
                rows.append(
                    dict(
                        ocean=name,
                        frequency_hz=f,
                        variant=variant,
                        c0=c0,
                        dr_m=dr,
                        angles_deg=angles.tolist(),
                        loss_db_per_10km=loss.tolist(),
                    )
                )
                print(
                    f"{name:9s} {f:4.0f} {variant:10s} {dr:5.1f}"
                    + "".join(f"{x:7.1f}" for x in loss)
                )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--ocean", nargs="+", default=["temperate", "munk"])
    parser.add_argument("--frequency", nargs="+", type=float, default=[100.0, 300.0])
    parser.add_argument("--source-depth", nargs="+", type=float, default=[100.0, 500.0])
    parser.add_argument("--max-range", type=float, default=20000.0, help="m")
    parser.add_argument(
        "--variants",
        nargs="+",
        default=["default", "dr1"],
        choices=sorted(VARIANTS),
        help="PyRAM settings tried in the Munk ocean (the temperate ocean: default only)",
    )
    parser.add_argument(
        "--check-reference",
        action="store_true",
        help="also compute a finer reference (FINE_REFERENCE) and print how far the default "
        "one is from it (the reference's own discretisation error)",
    )
    parser.add_argument(
        "--part",
        choices=["fields", "propagator"],
        default="fields",
        help="fields: the PE-vs-reference table; propagator: the Pade damping by angle",
    )
    parser.add_argument("--json", help="write the rows to this JSON file")
    args = parser.parse_args()
    if args.part == "propagator":
        write_json(args.json, print_propagator(args))
        return

    grid = FieldGrid(max_range=args.max_range, range_step=50.0, max_depth=1000.0, depth_step=5.0)
    settings_ref = ReferenceSettings()
    rows: list[dict[str, Any]] = []
    print(
        "|TL_PE - TL_ref| (dB) of TL smoothed over 1 km in range, mean/max per band; "
        "'bias': mean(PE - ref), > 0 = PE too lossy; CPU s per field"
    )
    head = f"{'ocean':9s} {'f':>4s} {'zs':>4s} {'variant':9s} {'depth m':>9s}"
    for r_lo, r_hi in RANGE_BANDS:
        head += f" {f'{r_lo / 1e3:g}-{r_hi / 1e3:g} km mean/max bias':>24s}"
    print(head + f" {'PE s':>6s} {'ref s':>6s}")
    for name in args.ocean:
        ocean = load_ocean(name)
        variants = ["default"] if name == "temperate" else args.variants
        for f in args.frequency:
            for zs in args.source_depth:
                probe = compute_field(
                    ocean, f, zs, FieldGrid(max_range=100.0, range_step=50.0), SolverSettings()
                )  # the grid's ranges and depths, and numba compiled before timing
                del probe
                ranges = np.arange(1, round(args.max_range / 50.0) + 1) * 50.0
                depths = np.arange(201) * 5.0
                t0 = time.process_time()
                ref = reference_field(
                    ocean, f, zs, ranges, depths, settings_ref, depth_cell=5.0, cell_points=3
                )
                t_ref = time.process_time() - t0
                if args.check_reference:
                    fine = reference_field(
                        ocean, f, zs, ranges, depths, FINE_REFERENCE, depth_cell=5.0, cell_points=3
                    )
                    d = np.abs(
                        range_smoothed_tl(ref, ranges, SMOOTHING_M)
                        - range_smoothed_tl(fine, ranges, SMOOTHING_M)
                    )[1:, ranges >= 1000.0]
                    print(
                        f"{name:9s} {f:4.0f} {zs:4.0f} reference vs finer reference "
                        f"{FINE_REFERENCE}: smoothed |d| mean {d.mean():.3f} max {d.max():.3f} dB "
                        "(1-20 km, 5-1000 m)",
                        flush=True,
                    )
                    rows.append(
                        dict(
                            ocean=name,
                            frequency_hz=f,
                            source_depth_m=zs,
                            variant="fine_reference",
                            mean_abs_db=float(d.mean()),
                            max_abs_db=float(d.max()),
                        )
                    )
                for variant in variants:
                    settings = SolverSettings(**VARIANTS[variant])
                    t0 = time.process_time()
                    fld = compute_field(ocean, f, zs, grid, settings)
                    t_pe = time.process_time() - t0
                    stats = band_stats(fld.values[:, 1:], ref, ranges, depths)
                    rows.append(
                        dict(
                            ocean=name,
                            frequency_hz=f,
                            source_depth_m=zs,
                            variant=variant,
                            settings=settings.to_dict(),
                            pe_cpu_s=t_pe,
                            reference_cpu_s=t_ref,
                            bands=stats,
                        )
                    )
                    for z_lo, z_hi in DEPTH_BANDS:
                        cells = [s for s in stats if s["depth_band_m"] == [z_lo, z_hi]]
                        line = f"{name:9s} {f:4.0f} {zs:4.0f} {variant:9s} {z_lo:4.0f}-{z_hi:<4.0f}"
                        for s in cells:
                            cell = (
                                f"{s['mean_abs_db']:.2f}/{s['max_abs_db']:.2f} "
                                f"{s['mean_signed_db']:+.2f}"
                            )
                            line += f" {cell:>24s}"
                        print(line + f" {t_pe:6.1f} {t_ref:6.1f}", flush=True)
    print("\nworst of the depth x range bands: mean |d| (its band), max |d| (dB); CPU s per field")
    for row in rows:
        if "bands" not in row:
            continue
        worst = max(row["bands"], key=lambda b: b["mean_abs_db"])
        band = f"{worst['depth_band_m'][0]:.0f}-{worst['depth_band_m'][1]:.0f} m, " + (
            f"{worst['range_band_m'][0] / 1e3:.0f}-{worst['range_band_m'][1] / 1e3:.0f} km"
        )
        print(
            f"{row['ocean']:9s} {row['frequency_hz']:4.0f} {row['source_depth_m']:4.0f} "
            f"{row['variant']:10s} {worst['mean_abs_db']:5.2f} ({band:17s}) "
            f"{max(b['max_abs_db'] for b in row['bands']):6.2f} {row['pe_cpu_s']:6.1f}"
        )
    write_json(args.json, rows, reference_settings=settings_ref.__dict__)


if __name__ == "__main__":
    main()
