"""Cost of transmission-loss fields: cold (PyRAM) and cached time per field, lookup throughput.

    python benchmarks/tl_fields.py                       # both oceans, 100 / 300 / 1000 Hz
    python benchmarks/tl_fields.py --ocean temperate --frequency 300 --json out.json

Uses a fresh temporary cache, the default grid (0-40 km x 0-1000 m, 50 m x 5 m cells) and the
default solver settings. Prints a table; ``--json`` writes the rows.
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np
from common import write_json  # benchmarks/common.py: {"meta", "rows"} JSON

from bot_env.acoustics.cache import FieldCache
from bot_env.acoustics.loss_model import TransmissionLossModel


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--ocean", nargs="+", default=["temperate", "munk"])
    parser.add_argument("--frequency", nargs="+", type=float, default=[100.0, 300.0, 1000.0])
    parser.add_argument("--source-depth", type=float, default=100.0)
    parser.add_argument("--lookup-points", type=int, default=1_000_000)
    parser.add_argument("--json", help="write the rows to this JSON file")
    args = parser.parse_args()

    t0 = time.perf_counter()
    import pyram.PyRAM  # noqa: F401  (numba compiles here, once per process)

    print(f"PyRAM import + numba compile: {time.perf_counter() - t0:.2f} s (once per process)")
    rows = []
    rng = np.random.default_rng(0)
    head = f"{'ocean':10s} {'f Hz':>6s} {'cold s':>8s} {'cpu s':>7s} {'cached ms':>10s}"
    print(head + f" {'MB':>6s} {'lookup Mpts/s':>14s}")
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.ocean:
            for f in args.frequency:
                cache = FieldCache(tmp)
                model = TransmissionLossModel(name, f, cache=cache)
                w0, c0 = time.perf_counter(), time.process_time()
                field = model.field(args.source_depth)
                cold, cpu = time.perf_counter() - w0, time.process_time() - c0
                loads = []
                for _ in range(5):
                    fresh = TransmissionLossModel(name, f, cache=FieldCache(tmp))
                    w0 = time.perf_counter()
                    fresh.field(args.source_depth)
                    loads.append(time.perf_counter() - w0)
                n = args.lookup_points
                r = rng.uniform(0, field.max_range, n)
                z = rng.uniform(0, field.max_depth, n)
                field.tl(r[:1000], z[:1000])  # warm-up
                w0 = time.perf_counter()
                field.tl(r, z)
                rate = n / (time.perf_counter() - w0) / 1e6
                size_mb = cache.path_for(model.key(args.source_depth)).stat().st_size / 1e6
                row = dict(
                    ocean=name,
                    frequency=f,
                    cold_s=cold,
                    cold_cpu_s=cpu,
                    cached_ms=1000 * float(np.median(loads)),
                    file_mb=size_mb,
                    lookup_mpts_per_s=rate,
                    solver_steps_m=field.metadata["solver_steps_m"],
                )
                rows.append(row)
                print(
                    f"{name:10s} {f:6.0f} {cold:8.2f} {cpu:7.2f} {row['cached_ms']:10.1f} "
                    f"{size_mb:6.2f} {rate:14.1f}"
                )
    write_json(args.json, rows)


if __name__ == "__main__":
    main()
