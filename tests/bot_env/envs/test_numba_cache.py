"""numba's disk cache: a second process finds every kernel the vector env runs (issue 25).

Two fresh Python processes share one empty ``NUMBA_CACHE_DIR``; each builds scenario 3's vector
env (coarse fields, the TMA on), with the default and the planner's observation features, and
steps it. The first compiles the kernels and writes the cache; the second must load every
kernel it runs from there and compile none (numba's dispatcher ``stats``: a cache miss is a
compilation). No wall time is measured (``benchmarks/numba_start.py`` measures it).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

from helpers import ROOT

#: scenario 3 with coarse fields (seconds to compute), the TMA as configured
COARSE = {
    "fields": {
        "grid": {"range_step": 1000.0, "depth_step": 50.0},
        "solver": {"dr_wavelengths": 30.0, "dz_wavelengths": 0.25},
    },
}

CHILD = """
import json, sys
import numpy as np
from numba.core.dispatcher import Dispatcher
from bot_env.envs.vector_env import BOTVectorEnv

overrides = json.loads(sys.argv[1])
updates = 0
for features in (None, "planner"):
    venv = BOTVectorEnv("scenario3", num_envs=2, observation_features=features, **overrides)
    rng = np.random.default_rng(0)
    obs, info = venv.reset(seed=3)
    for _ in range(30):
        mask = info["action_mask"]
        actions = [int(rng.choice(np.flatnonzero(m))) for m in mask]
        obs, reward, terminated, truncated, info = venv.step(np.array(actions))
        updates += int(info["detected"].sum())
kernels = {}
for name, module in list(sys.modules.items()):
    if name.startswith("bot_env"):
        for attr, obj in vars(module).items():
            if isinstance(obj, Dispatcher) and obj.py_func.__module__ == name and obj.signatures:
                kernels[name + "." + attr] = [
                    sum(obj.stats.cache_misses.values()), sum(obj.stats.cache_hits.values())
                ]
print(json.dumps({"kernels": kernels, "detections": updates}))
"""


def _fresh_process(numba_cache) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(numba_cache))
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    out = subprocess.run(
        [sys.executable, "-c", CHILD, json.dumps(COARSE)],
        capture_output=True,
        text=True,
        env=env,
        timeout=900,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_a_second_process_loads_every_vector_env_kernel_from_the_cache(tmp_path):
    first = _fresh_process(tmp_path / "numba")
    assert first["detections"] > 0  # the TMA updated: its update kernel ran
    compiled = {name for name, (misses, _) in first["kernels"].items() if misses}
    for kernel in ("bot_env.tma.ukf_kernel.predict_rows", "bot_env.tma.ukf_kernel.update_rows"):
        assert kernel in compiled, sorted(compiled)
    second = _fresh_process(tmp_path / "numba")
    again = sorted(name for name, (misses, _) in second["kernels"].items() if misses)
    assert again == [], f"compiled again in a second process: {again}"
    loaded = {name for name, (_, hits) in second["kernels"].items() if hits}
    assert {"bot_env.tma.ukf_kernel.update_rows", "bot_env.sim.kernels.losses_rows"} <= loaded
