"""``bot train``: one training run of an RL baseline into a run folder.

``bot train --algo ppo --env bot_env/Scenario1-v0 --timesteps 100000 --seed 0`` writes
``runs/<algo>/<env>/<seed>/`` with:

* ``model.zip`` (the final model) and ``best_model.zip`` (best on the held-out evaluation
  seeds), ``vecnormalize.pkl`` when observations/rewards are normalized;
* ``config.yaml``, the resolved hyperparameters, and ``run.json`` (command, seed, steps, wall
  time, library versions);
* ``learning_curve.csv``: mean evaluation reward per evaluation;
* ``tb/``: TensorBoard logs, when ``tensorboard`` is installed.

Hyperparameters come from :mod:`agents.rl.hyperparameters`. Torch runs with one thread: on 2
cores the default of 2 threads made small-network PPO several times slower. A trained model
plugs into evaluation as ``--agent ppo:runs/ppo/.../model.zip`` (:mod:`agents.rl.policy`).
"""

from __future__ import annotations

import csv
import importlib.util
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from agents.rl.algorithms import algo_class, library_versions
from agents.rl.hyperparameters import (
    EVAL_SEED_OFFSET,
    RunSettings,
    check_hyperparameters,
    hyperparameter_file,
    load_hyperparameters,
    plain_policy_kwargs,
    policy_kwargs,
    split_run_settings,
)


def _progress_callback(total: int) -> Any:
    """A tqdm progress bar over training steps (SB3's own bar needs ``rich``)."""
    from stable_baselines3.common.callbacks import BaseCallback
    from tqdm.auto import tqdm

    class Bar(BaseCallback):
        def _on_training_start(self) -> None:
            self.bar = tqdm(total=total, unit="step", desc="training")

        def _on_step(self) -> bool:
            self.bar.n = self.num_timesteps
            self.bar.refresh()
            return True

        def _on_training_end(self) -> None:
            self.bar.close()

    return Bar()


def training_env_kwargs(env_id: str, env_kwargs: dict[str, Any] | None) -> dict[str, Any]:
    """The env overrides of a training run: the user's, plus the numba UKF with TMA.

    The numba UKF equals filterpy to ~1e-8 (tests/bot_env/tma/test_tma.py) and makes the TMA
    scenarios about 5x faster to simulate; evaluation keeps the configured kernel.
    """
    from bot_env.registration import SCENARIO_IDS
    from bot_env.scenario import read_scenario_dict

    kwargs = dict(env_kwargs or {})
    name = SCENARIO_IDS.get(env_id)
    if name and read_scenario_dict(name).get("tma") and "tma" not in kwargs:
        kwargs["tma"] = {"kernel": "numba"}
    return kwargs


def training_vec_env(env_id: str, seed: int, settings: RunSettings, kwargs: dict) -> Any:
    """The training VecEnv: ``n_envs`` BOTEnvs in SB3's DummyVecEnv, or the native vector env.

    Either way env ``i`` starts from seed ``seed + i`` (SB3's convention) and continues its
    own generator at later resets. The native one (:class:`~bot_env.envs.vector_env.
    BOTVectorEnv` through :class:`~agents.rl.vec_adapter.SB3VecEnv`, with SB3's VecMonitor for
    the episode statistics) steps the episodes as arrays: the same episodes, many times faster.
    """
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

    if settings.vec == "dummy":
        return make_vec_env(
            env_id, n_envs=settings.n_envs, seed=seed, vec_env_cls=DummyVecEnv, env_kwargs=kwargs
        )
    from agents.rl.vec_adapter import SB3VecEnv
    from bot_env.envs.vector_env import BOTVectorEnv
    from bot_env.registration import SCENARIO_IDS

    native = BOTVectorEnv(SCENARIO_IDS[env_id], num_envs=settings.n_envs, **kwargs)
    venv = VecMonitor(SB3VecEnv(native, info_keys=()))
    venv.seed(seed)
    return venv


def normalized_training_env(
    env_id: str, seed: int, settings: RunSettings, kwargs: dict, gamma: float
) -> Any:
    """The training VecEnv of a run (see :func:`training_vec_env`), normalized if asked.

    In ``VecNormalize`` (observations and rewards, discounted with ``gamma``) when
    ``settings.normalize``.
    """
    from stable_baselines3.common.vec_env import VecNormalize

    venv = training_vec_env(env_id, seed, settings, kwargs)
    if settings.normalize:
        venv = VecNormalize(venv, norm_obs=True, norm_reward=True, gamma=gamma)
    return venv


def make_model(
    algo: str,
    venv: Any,
    seed: int,
    settings: RunSettings,
    params: dict[str, Any],
    pk: dict[str, Any],
    tensorboard_log: str | None = None,
) -> Any:
    """The SB3 / sb3-contrib model of a run on ``venv`` (``params`` without policy_kwargs)."""
    return algo_class(algo)(
        settings.policy,
        venv,
        seed=seed,
        verbose=0,
        policy_kwargs=pk,
        tensorboard_log=tensorboard_log,
        **params,
    )


def _make_envs(env_id: str, seed: int, settings: RunSettings, kwargs: dict, gamma: float):
    """Training and held-out evaluation VecEnvs (normalized when ``settings.normalize``)."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    venv = normalized_training_env(env_id, seed, settings, kwargs, gamma)
    if settings.vec == "dummy":
        eval_env = make_vec_env(
            env_id,
            n_envs=1,
            seed=seed + EVAL_SEED_OFFSET,
            vec_env_cls=DummyVecEnv,
            env_kwargs=kwargs,
        )
    else:  # wrapped like the native training env (VecMonitor), as SB3's normalization sync needs
        import gymnasium as gym
        from stable_baselines3.common.vec_env import VecMonitor

        eval_env = VecMonitor(DummyVecEnv([lambda: gym.make(env_id, **kwargs)]))
        eval_env.seed(seed + EVAL_SEED_OFFSET)
    if settings.normalize:
        eval_env = VecNormalize(eval_env, norm_obs=True, norm_reward=False, training=False)
    return venv, eval_env


def _eval_callback(algo: str, eval_env: Any, settings: RunSettings, run_dir: Path) -> Any:
    from stable_baselines3.common.callbacks import EvalCallback

    eval_cls: type = EvalCallback
    if algo == "maskable_ppo":
        from sb3_contrib.common.maskable.callbacks import MaskableEvalCallback

        eval_cls = MaskableEvalCallback
    return eval_cls(
        eval_env,
        n_eval_episodes=settings.eval_episodes,
        eval_freq=max(settings.eval_freq // settings.n_envs, 1),
        best_model_save_path=str(run_dir),
        log_path=str(run_dir),
        deterministic=True,
        verbose=0,
    )


def train(
    algo: str,
    env_id: str,
    timesteps: int,
    seed: int = 0,
    out_root: str | Path = "runs",
    config_path: str | Path | None = None,
    progress: bool = True,
    env_kwargs: dict[str, Any] | None = None,
    command: str | None = None,
    overrides: dict[str, Any] | None = None,
) -> Path:
    """Train one RL baseline; returns its run folder (see the module docstring).

    ``command`` is recorded in ``run.json`` (default: this process's command line; pass it
    when the run executes in a worker, whose own command line means nothing). ``overrides``
    update the hyperparameter file's entry (run settings such as ``vec`` and ``n_envs``
    included) before anything is built.
    """
    import torch

    torch.set_num_threads(1)
    algo_class(algo)  # an unknown algorithm fails before anything is written
    loaded = {**load_hyperparameters(algo, env_id, config_path), **(overrides or {})}
    settings, params = split_run_settings(algo, loaded)
    # names and types against the constructors, before any env is built or file written
    check_hyperparameters(algo, settings, params, hyperparameter_file(algo, config_path))
    run_dir = Path(out_root) / algo / env_id.replace("/", "_") / str(seed)
    run_dir.mkdir(parents=True, exist_ok=True)
    kwargs = training_env_kwargs(env_id, env_kwargs)
    venv, eval_env = _make_envs(env_id, seed, settings, kwargs, params.get("gamma", 0.99))
    pk = policy_kwargs(params.pop("policy_kwargs", None))
    # TensorBoard logs (runs/<algo>/<env>/<seed>/tb) only when tensorboard is installed.
    tb_log = str(run_dir / "tb") if importlib.util.find_spec("tensorboard") else None
    model = make_model(algo, venv, seed, settings, params, pk, tb_log)
    eval_cb = _eval_callback(algo, eval_env, settings, run_dir)
    callbacks = [eval_cb] + ([_progress_callback(timesteps)] if progress else [])
    # SB3's EvalCallback copies the training env's VecNormalize statistics to the
    # evaluation env before each evaluation (sync_envs_normalization)
    t0 = time.perf_counter()
    model.learn(total_timesteps=int(timesteps), callback=callbacks)
    wall = time.perf_counter() - t0
    model.save(run_dir / "model.zip")
    if settings.normalize:
        venv.save(str(run_dir / "vecnormalize.pkl"))
    _write_run_files(
        run_dir, algo, env_id, settings, params, pk, kwargs, seed, timesteps, wall, command
    )
    return run_dir


def _write_run_files(
    run_dir: Path,
    algo: str,
    env_id: str,
    settings: RunSettings,
    params: dict,
    pk: dict,
    env_kwargs: dict,
    seed: int,
    timesteps: int,
    wall: float,
    command: str | None,
) -> None:
    """``config.yaml`` (resolved settings), ``learning_curve.csv`` and ``run.json``."""
    resolved = {
        "algo": algo,
        "env": env_id,
        "policy": settings.policy,
        "n_envs": settings.n_envs,
        "normalize": settings.normalize,
        "eval_freq": settings.eval_freq,
        "eval_episodes": settings.eval_episodes,
        "vec": settings.vec,
        "hyperparameters": {**params, "policy_kwargs": plain_policy_kwargs(pk)},
    }
    (run_dir / "config.yaml").write_text(yaml.safe_dump(resolved, sort_keys=False))
    _write_learning_curve(run_dir)
    info = {
        "command": command if command is not None else " ".join(sys.argv),
        "algo": algo,
        "env": env_id,
        "env_kwargs": env_kwargs,
        "seed": seed,
        "timesteps": int(timesteps),
        "wall_time_s": wall,
        "versions": library_versions(),
    }
    (run_dir / "run.json").write_text(json.dumps(info, indent=2))


def _write_learning_curve(run_dir: Path) -> None:
    path = run_dir / "evaluations.npz"
    rows = []
    if path.exists():
        data = np.load(path)
        for t, r in zip(data["timesteps"], data["results"], strict=True):
            rows.append(
                {
                    "timesteps": int(t),
                    "mean_reward": float(np.mean(r)),
                    "std_reward": float(np.std(r)),
                }
            )
    with open(run_dir / "learning_curve.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=["timesteps", "mean_reward", "std_reward"])
        writer.writeheader()
        writer.writerows(rows)
