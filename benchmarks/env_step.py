"""Env speed: steps/s per scenario with random feasible actions, and where the time goes.

    python benchmarks/env_step.py                   # all four scenarios
    python benchmarks/env_step.py --steps 20000 --json out.json

For each registered scenario: raw env steps/s (``env.unwrapped``) and through ``gym.make``'s
wrappers, with the TMA kernel as configured (filterpy) and, for scenarios with TMA, with the
numba kernel and without TMA. The share of time spent in the filter and in TL lookups comes
from cProfile over the raw env. Fields are taken from the cache (computed on first use).
"""

from __future__ import annotations

import argparse
import cProfile
import json
import pstats
import time

import gymnasium as gym
import numpy as np

import bot_env


def run(env, steps: int, seed: int = 0) -> float:
    """Steps per second over ``steps`` random feasible actions (resets included).

    The random choices are drawn in bulk beforehand so that the benchmark measures the env,
    not ``Generator.choice`` (about 8 us per call)."""
    u = np.random.default_rng(seed).random(steps)
    obs, info = env.reset(seed=seed)
    t0 = time.perf_counter()
    ep = 0
    for i in range(steps):
        feasible = np.flatnonzero(info["action_mask"])
        obs, r, term, trunc, info = env.step(int(feasible[int(u[i] * feasible.size)]))
        if term or trunc:
            ep += 1
            obs, info = env.reset(seed=seed + ep)
    return steps / (time.perf_counter() - t0)


def profile_shares(env, steps: int) -> dict[str, float]:
    """Fraction of cumulative time in the TMA and in TL lookups (cProfile)."""
    prof = cProfile.Profile()
    prof.enable()
    run(env, steps)
    prof.disable()
    stats = pstats.Stats(prof)
    total = sum(
        v[3] for k, v in stats.stats.items() if k[2] in ("step", "reset") and "bot_env.py" in k[0]
    )

    def cum(pred):
        return sum(v[3] for k, v in stats.stats.items() if pred(k))

    tma = cum(lambda k: "tma" in k[0] and k[2] in ("step", "initialize"))
    tl = cum(lambda k: k[2] in ("point_losses",))
    return {"tma_share": tma / total if total else 0.0, "tl_share": tl / total if total else 0.0}


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=10_000)
    parser.add_argument("--json")
    args = parser.parse_args()
    rows = []
    print(
        f"{'env':22s} {'variant':16s} {'raw steps/s':>12s} {'gym.make steps/s':>17s} "
        f"{'TMA %':>6s} {'TL %':>5s}"
    )
    for env_id in sorted(bot_env.SCENARIO_IDS):
        has_tma = gym.make(env_id).unwrapped.scenario.tma is not None
        variants = {"default": {}}
        if has_tma:
            variants["numba TMA"] = {"tma": {"kernel": "numba"}}
            variants["no TMA"] = {"tma": None, "state_source": "true"}
        for name, overrides in variants.items():
            made = gym.make(env_id, **overrides)
            raw = made.unwrapped
            run(raw, 200)  # warm-up (numba compile, caches)
            sps_raw = run(raw, args.steps)
            sps_made = run(made, args.steps)
            shares = profile_shares(raw, min(args.steps, 3000))
            row = dict(
                env=env_id,
                variant=name,
                raw_steps_per_s=sps_raw,
                made_steps_per_s=sps_made,
                **shares,
            )
            rows.append(row)
            print(
                f"{env_id:22s} {name:16s} {sps_raw:12.0f} {sps_made:17.0f} "
                f"{100 * shares['tma_share']:6.1f} {100 * shares['tl_share']:5.1f}"
            )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=2)


if __name__ == "__main__":
    main()
