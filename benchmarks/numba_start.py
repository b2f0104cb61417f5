"""Start-up of the native vector env in a fresh process: numba's compile cache, cold and warm.

    python benchmarks/numba_start.py                         # scenario 3, N = 8, 23 steps
    python benchmarks/numba_start.py --scenario scenario1 --num-envs 64 --json out.json
    git worktree add /tmp/before REV && python benchmarks/numba_start.py --baseline /tmp/before

Each row is a fresh Python process that imports the vector env, builds
``BOTVectorEnv(scenario, num_envs=N)`` (TL fields from the TL cache, computed first if
missing), resets it and steps it with random feasible actions. The processes of one code tree
share one empty numba cache (``NUMBA_CACHE_DIR``, a temporary folder): the first (``cold``)
compiles every kernel and writes the cache, the second (``warm``) should only read it, as
every process after the first does on a user's machine. ``--baseline DIR`` runs the same two
processes on another code tree (``PYTHONPATH=DIR``, an earlier commit's worktree) first.

Columns: seconds to import ``bot_env.envs.vector_env``, to build the env, to reset it and run
the first ``--steps`` steps, the mean milliseconds per step of the next ``--steps`` steps
(compiled by then), and the kernels of ``bot_env`` that this process compiled and that it
loaded from the cache (numba's dispatcher ``stats.cache_misses`` / ``stats.cache_hits``,
summed over signatures). ``--json`` writes ``{"meta": {...}, "rows": [...]}``
(``benchmarks/common.py``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from common import print_table, write_json  # benchmarks/common.py: {"meta", "rows"} JSON


def kernel_counts(prefix: str = "bot_env") -> dict[str, dict[str, int]]:
    """Each numba dispatcher of the modules under ``prefix`` with a signature: how it got it.

    Returns
    -------
    dict
        ``"module.name"`` -> ``{"compiled": cache misses, "loaded": cache hits}``.
    """
    from numba.core.dispatcher import Dispatcher

    out = {}
    for name, module in list(sys.modules.items()):
        if not (name == prefix or name.startswith(prefix + ".")):
            continue
        for attr, obj in vars(module).items():
            if isinstance(obj, Dispatcher) and obj.py_func.__module__ == name and obj.signatures:
                stats = obj.stats
                out[f"{name}.{attr}"] = {
                    "compiled": int(sum(stats.cache_misses.values())),
                    "loaded": int(sum(stats.cache_hits.values())),
                }
    return out


def child(scenario: str, num_envs: int, steps: int, seed: int, out: Path) -> None:
    """One process's measurement, written to ``out`` (JSON)."""
    t0 = time.perf_counter()
    import numpy as np

    from bot_env.envs.vector_env import BOTVectorEnv

    t_import = time.perf_counter() - t0
    t0 = time.perf_counter()
    venv = BOTVectorEnv(scenario, num_envs=num_envs)
    t_make = time.perf_counter() - t0
    rng = np.random.default_rng(seed)

    def step_all(info: dict) -> dict:
        mask = info["action_mask"]
        k = (rng.random(num_envs) * mask.sum(axis=1)).astype(np.int64)
        actions = np.argmax(np.cumsum(mask, axis=1) > k[:, None], axis=1)
        return venv.step(actions)[4]

    t0 = time.perf_counter()
    _, info = venv.reset(seed=seed)
    for _ in range(steps):
        info = step_all(info)
    t_first = time.perf_counter() - t0
    t0 = time.perf_counter()
    for _ in range(steps):
        info = step_all(info)
    t_next = time.perf_counter() - t0
    kernels = kernel_counts()
    row = {
        "import_s": t_import,
        "make_s": t_make,
        "first_steps_s": t_first,
        "next_step_ms": 1000.0 * t_next / steps,
        "kernels_compiled": sum(k["compiled"] for k in kernels.values()),
        "kernels_loaded": sum(k["loaded"] for k in kernels.values()),
        "compiled": sorted(name for name, k in kernels.items() if k["compiled"]),
    }
    out.write_text(json.dumps(row))


def measure(tree: str | None, args: argparse.Namespace) -> list[dict[str, Any]]:
    """The cold and the warm process of code tree ``tree`` (None: this one), one numba cache."""
    rows = []
    with tempfile.TemporaryDirectory(prefix="numba-cache-") as cache:
        for run in ("cold", "warm"):
            env = dict(os.environ, NUMBA_CACHE_DIR=cache)
            if tree is not None:
                env["PYTHONPATH"] = os.pathsep.join([tree, env.get("PYTHONPATH", "")])
            out = Path(cache) / f"{run}.json"
            argv = [sys.executable, __file__, "--child", str(out), "--scenario", args.scenario]
            argv += ["--num-envs", str(args.num_envs), "--steps", str(args.steps)]
            argv += ["--seed", str(args.seed)]
            subprocess.run(argv, env=env, check=True, stdout=subprocess.DEVNULL)
            row = json.loads(out.read_text())
            rows.append({"tree": tree or "this", "process": run, **row})
            print(
                f"{tree or 'this'} {run}: first steps {row['first_steps_s']:.2f} s, "
                f"{row['kernels_compiled']} kernels compiled",
                flush=True,
            )
    return rows


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", default="scenario3")
    p.add_argument("--num-envs", type=int, default=8)
    p.add_argument("--steps", type=int, default=23, help="steps timed cold, then warm")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--baseline", default=None, help="another code tree, measured first")
    p.add_argument("--json", default=None, help="write {meta, rows} JSON here")
    p.add_argument("--child", type=Path, default=None, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.child is not None:
        child(args.scenario, args.num_envs, args.steps, args.seed, args.child)
        return
    rows = []
    for tree in ([args.baseline] if args.baseline else []) + [None]:
        rows += measure(tree, args)
    table = [
        [
            str(r["tree"]),
            r["process"],
            f"{r['import_s']:.2f}",
            f"{r['make_s']:.2f}",
            f"{r['first_steps_s']:.2f}",
            f"{r['next_step_ms']:.1f}",
            str(r["kernels_compiled"]),
            str(r["kernels_loaded"]),
        ]
        for r in rows
    ]
    header = ["tree", "process", "import s", "make s", "reset+first s", "next ms/step"]
    header += ["compiled", "loaded"]
    title = f"{args.scenario}, N = {args.num_envs}, {args.steps} steps, numba cache per tree"
    print_table(title, header, table)
    for r in rows:
        if r["compiled"] and r["process"] == "warm":
            print(f"{r['tree']} warm: compiled again: {', '.join(r['compiled'])}")
    write_json(args.json, rows)


if __name__ == "__main__":
    main()
