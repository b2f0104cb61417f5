"""Env speed: steps/s per scenario with random feasible actions, single env and vector env.

    python benchmarks/env_step.py                   # all five scenarios
    python benchmarks/env_step.py --steps 2000 --num-envs 1 64 1024 --json out.json
    git worktree add /tmp/before REV && python benchmarks/env_step.py --baseline /tmp/before

``--baseline DIR`` measures another code tree (an earlier commit's worktree) in the same run:
every scenario is measured in a fresh process, that tree's and this one's alternately
(``PYTHONPATH=DIR`` makes ``import bot_env`` find it), and the table gives both and their ratio
(after / before). The variants are named by their kernel, so a tree whose default kernel
differs is compared variant for variant and default against default.

Single env (:class:`BOTEnv`): raw env steps/s (``env.unwrapped``) and through ``gym.make``'s
wrappers, with the TMA kernel as configured (numba) and, for scenarios with TMA, with filterpy's
reference UKF and without TMA; the share of time spent in the filter and in TL lookups comes
from cProfile over the raw env.

Vector env (:class:`BOTVectorEnv`): env steps/s for each ``--num-envs`` N, as a ratio to the
single raw env measured in the same run (and, in scenarios 3-5, to the single env with the
filterpy reference). An env step is one decision of one env: the
NEXT_STEP autoreset steps (an env restarting) are timed but not counted, as a single env's
resets are timed but not counted. Fields are taken from the cache (computed on first use).
``--json`` writes ``{"meta": {...}, "rows": [...]}`` (``benchmarks/common.py``).
"""

from __future__ import annotations

import argparse
import cProfile
import json
import pstats
import tempfile
import time
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
from common import run_in_tree, write_json  # benchmarks/common.py: {"meta", "rows"} JSON

import bot_env
from bot_env.envs.vector_env import BOTVectorEnv

NUM_ENVS = (1, 16, 64, 256, 1024)
#: the clock steps/s are measured on: wall time, or (--clock cpu) this process's CPU time,
#: which other jobs on the machine disturb much less
CLOCK = time.perf_counter


def run(env, steps: int, seed: int = 0) -> float:
    """Steps per second over ``steps`` random feasible actions (resets included).

    The random choices are drawn in bulk beforehand so that the benchmark measures the env,
    not ``Generator.choice`` (about 8 us per call)."""
    u = np.random.default_rng(seed).random(steps)
    obs, info = env.reset(seed=seed)
    t0 = CLOCK()
    ep = 0
    for i in range(steps):
        feasible = np.flatnonzero(info["action_mask"])
        obs, r, term, trunc, info = env.step(int(feasible[int(u[i] * feasible.size)]))
        if term or trunc:
            ep += 1
            obs, info = env.reset(seed=seed + ep)
    return steps / (CLOCK() - t0)


def feasible_choice(mask: np.ndarray, u: np.ndarray) -> np.ndarray:
    """One random feasible action per row of ``mask`` (bool (N, A)) from uniforms ``u`` (N,)."""
    k = (u * mask.sum(axis=1)).astype(np.int64)
    return np.argmax(np.cumsum(mask, axis=1) > k[:, None], axis=1)


def run_vector(venv: BOTVectorEnv, seconds: float, seed: int = 0) -> tuple[float, int]:
    """Env steps per second of the vector env over at least ``seconds`` (and 5 steps).

    Returns (steps/s, vector steps run). Autoreset steps are timed, not counted.
    """
    n = venv.num_envs
    rng = np.random.default_rng(seed)
    obs, info = venv.reset(seed=seed)
    restarting = np.zeros(n, dtype=bool)
    counted = calls = 0
    t0 = CLOCK()
    while calls < 5 or CLOCK() - t0 < seconds:
        actions = feasible_choice(venv.action_masks(), rng.random(n))
        obs, r, term, trunc, info = venv.step(actions)
        counted += n - int(restarting.sum())
        restarting = term | trunc
        calls += 1
    return counted / (CLOCK() - t0), calls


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
    tl = cum(lambda k: k[2] in ("state_losses",))
    return {"tma_share": tma / total if total else 0.0, "tl_share": tl / total if total else 0.0}


def single_rows(env_ids: list[str], steps: int) -> list[dict]:
    """The single-env table (raw, gym.make, profile shares) for each scenario and variant."""
    rows = []
    print(
        f"{'env':22s} {'variant':16s} {'raw steps/s':>12s} {'gym.make steps/s':>17s} "
        f"{'TMA %':>6s} {'TL %':>5s}"
    )
    for env_id in env_ids:
        has_tma = gym.make(env_id).unwrapped.scenario.tma is not None
        variants: dict[str, dict] = {"default": {}}
        if has_tma:
            variants["filterpy TMA"] = {"tma": {"kernel": "filterpy"}}
            variants["no TMA"] = {"tma": None, "state_source": "true"}
        for name, overrides in variants.items():
            made = gym.make(env_id, **overrides)
            raw = made.unwrapped
            run(raw, 200)  # warm-up (numba compile, caches)
            sps_raw = run(raw, steps)
            sps_made = run(made, steps)
            shares = profile_shares(raw, min(steps, 3000))
            rows.append(
                dict(
                    kind="single",
                    env=env_id,
                    variant=name,
                    raw_steps_per_s=sps_raw,
                    made_steps_per_s=sps_made,
                    **shares,
                )
            )
            print(
                f"{env_id:22s} {name:16s} {sps_raw:12.0f} {sps_made:17.0f} "
                f"{100 * shares['tma_share']:6.1f} {100 * shares['tl_share']:5.1f}"
            )
    return rows


def vector_rows(
    env_ids: list[str], num_envs: list[int], seconds: float, single: list[dict]
) -> list[dict]:
    """The vector-env table: steps/s per N and the ratios to the single envs of this run."""
    base = {(r["env"], r["variant"]): r["raw_steps_per_s"] for r in single}
    rows = []
    print(
        f"\n{'env':22s} {'N':>5s} {'vector steps/s':>15s} {'x single':>9s} "
        f"{'x filterpy':>11s} {'steps':>6s}"
    )
    for env_id in env_ids:
        for n in num_envs:
            venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point")
            run_vector(venv, 0.0)  # warm-up: numba compile, first resets
            sps, calls = run_vector(venv, seconds)
            venv.close()
            ratio = sps / base[(env_id, "default")]
            reference = base.get((env_id, "filterpy TMA"))
            ratio_ref = sps / reference if reference else None
            rows.append(
                dict(
                    kind="vector",
                    env=env_id,
                    num_envs=n,
                    steps_per_s=sps,
                    vector_steps=calls,
                    ratio_to_single=ratio,
                    ratio_to_single_filterpy=ratio_ref,
                )
            )
            ref_text = f"{ratio_ref:11.1f}" if ratio_ref else f"{'-':>11s}"
            print(f"{env_id:22s} {n:5d} {sps:15.0f} {ratio:9.1f} {ref_text} {calls:6d}")
    return rows


def measured_in(tree: str | None, args: argparse.Namespace, env_id: str) -> list[dict]:
    """The rows of one scenario measured in a fresh process of code tree ``tree`` (None: this)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "rows.json"
        cmd = [__file__, "--env", env_id, "--steps", str(args.steps)]
        cmd += ["--seconds", str(args.seconds), "--json", str(out), "--clock", args.clock]
        cmd += ["--num-envs"]
        cmd += [str(n) for n in args.num_envs]
        run_in_tree(tree, cmd)
        return json.loads(out.read_text())["rows"]


def baseline_rows(env_ids: list[str], args: argparse.Namespace) -> list[dict]:
    """Before (``args.baseline``) and after (this tree), alternately per scenario, as rows."""
    rows = []
    print(f"{'env':22s} {'row':22s} {'before':>10s} {'after':>10s} {'after/before':>13s}")
    for env_id in env_ids:
        before = measured_in(args.baseline, args, env_id)
        after = measured_in(None, args, env_id)
        for b, a in zip(before, after, strict=False):
            key = "raw_steps_per_s" if a["kind"] == "single" else "steps_per_s"
            label = a["variant"] if a["kind"] == "single" else f"vector N={a['num_envs']}"
            if a["kind"] == "single" and b["variant"] != a["variant"]:
                label = f"{b['variant']} -> {a['variant']}"
            ratio = a[key] / b[key]
            rows.append(
                dict(env=env_id, row=label, before=b[key], after=a[key], after_over_before=ratio)
            )
            print(f"{env_id:22s} {label:22s} {b[key]:10.0f} {a[key]:10.0f} {ratio:13.2f}")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=10_000, help="single-env steps per run")
    parser.add_argument(
        "--num-envs", type=int, nargs="+", default=list(NUM_ENVS), help="vector env sizes N"
    )
    parser.add_argument(
        "--seconds", type=float, default=2.0, help="wall time per vector-env measurement (s)"
    )
    parser.add_argument("--env", nargs="+", default=sorted(bot_env.SCENARIO_IDS))
    parser.add_argument(
        "--baseline", metavar="DIR", help="also measure this code tree, alternately (see above)"
    )
    parser.add_argument(
        "--clock",
        choices=("wall", "cpu"),
        default="wall",
        help="time steps by wall clock (default) or by this process's CPU time (busy machines)",
    )
    parser.add_argument("--json")
    args = parser.parse_args()
    global CLOCK
    CLOCK = time.process_time if args.clock == "cpu" else time.perf_counter
    env_ids = [bot_env.registration.check_env_id(e, "--env") for e in args.env]
    if args.baseline:
        write_json(args.json, baseline_rows(env_ids, args))
        return
    with warnings.catch_warnings():
        # a random action is always feasible here; a diverged TMA estimate may be clipped
        warnings.simplefilter("ignore", RuntimeWarning)
        single = single_rows(env_ids, args.steps)
        vector = vector_rows(env_ids, args.num_envs, args.seconds, single)
    write_json(args.json, single + vector)


if __name__ == "__main__":
    main()
