"""How exactly reciprocity holds for PyRAM fields: TL(z1 -> z2, r) against TL(z2 -> z1, r).

    python benchmarks/reciprocity.py [--ocean temperate] [--json out.json]

For two depth pairs and ranges 0.5-20 km, the mean and 90th percentile of
|TL(z1 -> z2) - TL(z2 -> z1)| for point-sampled fields (PyRAM's physics: source and receiver
both points) and for cell-averaged planning fields with 10 m and 5 m depth cells (the receiver
side is averaged over a cell, the source is a point).
"""

from __future__ import annotations

import argparse

import numpy as np
from common import write_json  # benchmarks/common.py: {"meta", "rows"} JSON

from bot_env.acoustics.loss_model import TransmissionLossModel
from bot_env.acoustics.settings import FieldGrid, SolverSettings

PAIRS = [(100.0, 400.0), (50.0, 250.0)]


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--ocean", default="temperate")
    parser.add_argument("--frequency", nargs="+", type=float, default=[100.0, 300.0])
    parser.add_argument("--json")
    args = parser.parse_args()
    r = np.arange(500.0, 20_001.0, 50.0)
    rows = []
    print(f"{'f Hz':>6s} {'fields':28s} {'mean|d| dB':>10s} {'p90|d| dB':>10s}")
    for f in args.frequency:
        wavelength = 1500.0 / f
        variants = {
            # dr = 50/3 m and dz = 0.5 m divide the 50 m x 10 m grid: every query is a solver point
            "point-sampled": (
                FieldGrid(20_000.0, 50.0, 600.0, 10.0),
                SolverSettings(
                    dr_wavelengths=50 / 3 / wavelength,
                    dz_wavelengths=0.5 / wavelength,
                    cell_average=False,
                ),
            ),
            "cell-averaged, 10 m cells": (FieldGrid(20_000.0, 50.0, 600.0, 10.0), SolverSettings()),
            "cell-averaged, 5 m cells": (FieldGrid(20_000.0, 50.0, 600.0, 5.0), SolverSettings()),
        }
        for label, (grid, settings) in variants.items():
            model = TransmissionLossModel(
                args.ocean, f, grid=grid, settings=settings, use_reciprocity=False
            )
            d = np.concatenate(
                [np.abs(model.loss(a, b, r) - model.loss(b, a, r)) for a, b in PAIRS]
            )
            row = dict(
                frequency=f,
                fields=label,
                mean_abs_db=float(d.mean()),
                p90_abs_db=float(np.percentile(d, 90)),
            )
            rows.append(row)
            print(f"{f:6.0f} {label:28s} {row['mean_abs_db']:10.2f} {row['p90_abs_db']:10.2f}")
    write_json(args.json, rows)


if __name__ == "__main__":
    main()
