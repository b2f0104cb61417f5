"""Cost of one TMA filter step (predict + update): filterpy kernel against the numba kernel.

    python benchmarks/tma_filter.py                  # default step counts
    python benchmarks/tma_filter.py --json out.json  # also write the rows

Both kernels run the same seeded scenario (a target at about 10 km, a carrier turning every
15 minutes) after a warm-up; the numba compile time (first call, once per process) is reported
separately. Prints a table; ``--json`` writes the rows.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from common import write_json  # benchmarks/common.py: {"meta", "rows"} JSON

from bot_env.tma import TargetTracker, TMAConfig, measurement_function, process_model

DT = 60.0  # s
SIGMA_EPS = 0.005  # m/s^2, the simulated target's acceleration noise (and the filter's model)


def scenario(steps: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Measurements (steps, 2), carrier positions (steps, 2) and velocities (steps, 2).

    The target moves at constant velocity; the carrier (5 m/s) turns by 90 deg every 15 steps.
    """
    rng = np.random.default_rng(seed)
    cfg = TMAConfig()
    transition, _ = process_model(cfg, DT, SIGMA_EPS)
    target = np.array([6000.0, 2.0, 8000.0, -1.5, 200.0])
    sd = np.array([math.radians(cfg.bearing_std_deg), cfg.frequency_std_hz])
    z = np.empty((steps, 2))
    cxy = np.zeros((steps, 2))
    cv = np.empty((steps, 2))
    pos = np.zeros(2)
    for k in range(steps):
        heading = 0.5 * math.pi * ((k // 15) % 2)
        cv[k] = 5.0 * np.array([math.sin(heading), math.cos(heading)])
        pos = pos + DT * cv[k]
        cxy[k] = pos
        target = transition @ target
        z[k] = measurement_function(target, cxy[k], cv[k], cfg.sound_speed)
        z[k] += sd * rng.standard_normal(2)
    return z, cxy, cv


def time_kernel(kernel: str, steps: int, warmup: int) -> dict[str, float | str | int]:
    """Mean wall time (us) of predict + update after ``warmup`` steps."""
    z, cxy, cv = scenario(warmup + steps)
    tracker = TargetTracker(TMAConfig(kernel=kernel), DT, SIGMA_EPS)
    tracker.initialize(cxy[0], z[0, 0], z[0, 1])
    t0 = time.perf_counter()
    tracker.predict()
    tracker.update(z[1, 0], z[1, 1], cxy[1], cv[1])
    first = time.perf_counter() - t0
    for k in range(2, warmup):
        tracker.step((z[k, 0], z[k, 1]), cxy[k], cv[k])
    t0 = time.perf_counter()
    for k in range(warmup, warmup + steps):
        tracker.predict()
        tracker.update(z[k, 0], z[k, 1], cxy[k], cv[k])
    per_step = (time.perf_counter() - t0) / steps
    return {
        "kernel": kernel,
        "steps": steps,
        "us_per_step": per_step * 1e6,
        "first_step_s": first,
        "repairs": tracker.repairs,
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--steps-filterpy", type=int, default=2_000)
    parser.add_argument("--steps-numba", type=int, default=20_000)
    parser.add_argument("--warmup", type=int, default=50)
    parser.add_argument("--json", help="write the rows to this JSON file")
    args = parser.parse_args()

    rows = [
        time_kernel("filterpy", args.steps_filterpy, args.warmup),
        time_kernel("numba", args.steps_numba, args.warmup),
    ]
    ref = rows[0]["us_per_step"]
    for row in rows:
        row["speedup_vs_filterpy"] = ref / row["us_per_step"]
    print(f"{'kernel':10s} {'steps':>7s} {'us/step':>9s} {'speed-up':>9s} {'first step s':>13s}")
    for row in rows:
        print(
            f"{row['kernel']:10s} {row['steps']:7d} {row['us_per_step']:9.1f} "
            f"{row['speedup_vs_filterpy']:9.1f} {row['first_step_s']:13.3f}"
        )
    print("(first step of numba includes its compilation, once per process)")
    write_json(args.json, rows)


if __name__ == "__main__":
    main()
