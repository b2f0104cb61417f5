"""Helpers shared by the test modules (import with ``from helpers import ...``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def small_ocean_spec(**overrides) -> dict:
    """A 1000 m deep ocean with a weak thermocline: cheap for PyRAM at 100 Hz."""
    spec = {
        "name": "test-small",
        "water_depth": 1000.0,
        "sound_speed": {
            "kind": "thermocline",
            "surface_speed": 1510.0,
            "mixed_layer_depth": 50.0,
            "mixed_layer_gradient": 0.016,
            "thermocline_depth": 300.0,
            "thermocline_bottom_speed": 1490.0,
            "deep_gradient": 0.0165,
        },
        "seabed": {"sound_speed": 1600.0, "density": 1.8, "attenuation": 0.8},
        "volume_absorption": "thorp",
    }
    spec.update(overrides)
    return spec


def episode_cost(env, agent, seed):
    """Mean stage cost of one episode of ``agent``; fails if it ever sends an infeasible move."""
    from agents.experiments.evaluation import play_episode

    result, record = play_episode(env, agent, seed)
    replaced = (
        record.requested_action[record.controlled] != record.applied_action[record.controlled]
    )
    assert not replaced.any(), f"{agent.name} sent an infeasible action"
    return float(result.mean_cost)


def run_actions(env, agent, seed):
    """The actions ``agent`` takes in one episode from ``env.reset(seed=seed)``."""
    from bot_env.envs.decision_view import decision_view

    obs, info = env.reset(seed=seed)
    agent.end_episode()
    actions, done = [], False
    while not done:
        a = agent.decide(obs, decision_view(info))
        actions.append(a)
        obs, _, term, trunc, info = env.step(a)
        done = term or trunc
    return actions


def finite(x) -> bool:
    """True when every entry of ``x`` is finite."""
    return bool(np.all(np.isfinite(x)))


ROOT = Path(__file__).resolve().parent.parent  # the project's root (holds configs/, models/)


def reference_lloyd(
    x: np.ndarray, m: int, seed: int, max_iter: int = 200, rel_tol: float = 1e-7
) -> np.ndarray:
    """A Lloyd quantizer (scipy ``vq``) from ``m`` random samples of ``x`` (n, d) to a fixed
    point (relative distortion change < ``rel_tol``): an independent reference for the
    quantizers' tests. Returns the (m, d) centres."""
    from scipy.cluster.vq import vq

    rng = np.random.default_rng(seed)
    c = x[rng.choice(x.shape[0], m, replace=False)].copy()
    last = np.inf
    for _ in range(max_iter):
        lab, dist = vq(x, c, check_finite=False)
        d = float(np.mean(dist**2))
        counts = np.bincount(lab, minlength=m)
        sums = np.stack([np.bincount(lab, x[:, k], minlength=m) for k in range(x.shape[1])], 1)
        c = np.where(counts[:, None] > 0, sums / np.maximum(counts, 1)[:, None], c)
        if last - d < rel_tol * d:
            break
        last = d
    return c


def load_benchmark(name: str):
    """The module ``benchmarks/<name>.py`` (it imports ``benchmarks/common.py``)."""
    import importlib.util
    import sys

    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(ROOT / "benchmarks"))
    return module


def tiny_study(out, **changes):
    """Two MaskablePPO trials of 2048 steps on 8 envs, 3 held-out episodes of 5 decisions."""
    from dataclasses import replace

    from agents.experiments.tuning_config import StudyConfig

    cfg = StudyConfig(
        algo="maskable_ppo",
        env_id="bot_env/Scenario1-v0",
        trials=2,
        timesteps=2048,
        seed=0,
        out=out,
        n_envs=8,
        eval_episodes=3,
        eval_every=1024,
        sampler_startup_trials=1,
        pruner_startup_trials=1,
        env_kwargs={"horizon_steps": 5},
    )
    return replace(cfg, **changes)
