"""Convergence of PyRAM fields: which dr / dz / np give a planning field within 1 dB of one
computed at twice the resolution, and at what cost.

For each ocean and frequency, computes the field at each candidate setting and at twice its
resolution (dr/2, dz/2), and prints the mean and 95th percentile of |TL - TL_ref| over the
planning grid (cells with TL_ref <= 120 dB, the range that matters for detection), plus CPU
time. PyRAM's own defaults (range step np wavelengths, point-sampled output) are included for
comparison.

    python benchmarks/tl_convergence.py                      # both oceans, 100 and 300 Hz
    python benchmarks/tl_convergence.py --ocean temperate --frequency 1000 --json out.json
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from common import write_json  # benchmarks/common.py: {"meta", "rows"} JSON

from bot_env.acoustics.pyram_solver import compute_field
from bot_env.acoustics.settings import FieldGrid, SolverSettings
from bot_env.ocean import load_ocean

CANDIDATES = {
    "pyram-default: dr=np*lambda, point": dict(
        dr_wavelengths=8.0, dz_wavelengths=0.1, cell_average=False
    ),
    "dr=2, dz=0.1 lambda": dict(dr_wavelengths=2.0, dz_wavelengths=0.1),
    "dr=3, dz=0.05 lambda": dict(dr_wavelengths=3.0, dz_wavelengths=0.05),
    "dr=3, dz=0.025 lambda (default)": dict(dr_wavelengths=3.0, dz_wavelengths=0.025),
    "dr=3, dz=0.025 lambda, np=6": dict(dr_wavelengths=3.0, dz_wavelengths=0.025, pade_terms=6),
    "dr=3, dz=0.0125 lambda": dict(dr_wavelengths=3.0, dz_wavelengths=0.0125),
}


def _half(kw: dict) -> dict:
    """The same settings at twice the resolution (half dr and dz), cell-averaged."""
    return {
        **kw,
        "dr_wavelengths": kw["dr_wavelengths"] / 2,
        "dz_wavelengths": kw["dz_wavelengths"] / 2,
        "cell_average": True,
    }


def _diff(a, b, ceiling: float = 120.0) -> tuple[float, float]:
    """Mean and p95 of |a - b| (dB) over cells where the reference loss is <= ceiling."""
    mask = b.values <= ceiling
    d = np.abs(a.values - b.values)[mask]
    return float(d.mean()), float(np.percentile(d, 95))


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--ocean", nargs="+", default=["temperate", "munk"])
    parser.add_argument("--frequency", nargs="+", type=float, default=[100.0, 300.0])
    parser.add_argument("--source-depth", type=float, default=100.0)
    parser.add_argument("--json", help="write the rows to this JSON file")
    args = parser.parse_args()
    grid = FieldGrid()
    default = SolverSettings().to_dict()
    rows = []
    print(
        "|d| (dB) against twice the resolution (dr/2, dz/2) over cells with TL <= 120 dB; "
        "'<=100dB': mean over cells with TL <= 100 dB; 'vs conv.': against the default's "
        "twice-resolution field"
    )
    head = f"{'ocean':9s} {'f Hz':>5s} {'settings':36s} {'mean|d|':>8s} {'p95|d|':>7s} "
    print(head + f"{'<=100dB':>8s} {'vs conv.':>8s} {'cpu s':>6s}")
    for name in args.ocean:
        ocean = load_ocean(name)
        for f in args.frequency:
            conv = compute_field(
                ocean, f, args.source_depth, grid, SolverSettings(**_half(default))
            )
            for label, kw in CANDIDATES.items():
                t0 = time.process_time()
                try:
                    fld = compute_field(ocean, f, args.source_depth, grid, SolverSettings(**kw))
                    cpu = time.process_time() - t0
                    ref = compute_field(
                        ocean, f, args.source_depth, grid, SolverSettings(**_half(kw))
                    )
                except Exception as err:  # a failing setting is a result too
                    print(f"{name:9s} {f:5.0f} {label:36s} failed: {err}")
                    continue
                mean_d, p95_d = _diff(fld, ref)
                mean_100, _ = _diff(fld, ref, ceiling=100.0)
                mean_c, _ = _diff(fld, conv)
                rows.append(
                    dict(
                        ocean=name,
                        frequency=f,
                        settings=label,
                        mean_abs_db=mean_d,
                        p95_abs_db=p95_d,
                        mean_abs_tl100_db=mean_100,
                        mean_abs_vs_converged_db=mean_c,
                        cpu_s=cpu,
                    )
                )
                print(
                    f"{name:9s} {f:5.0f} {label:36s} {mean_d:8.2f} {p95_d:7.2f} "
                    f"{mean_100:8.2f} {mean_c:8.2f} {cpu:6.1f}"
                )
    write_json(args.json, rows)


if __name__ == "__main__":
    main()
