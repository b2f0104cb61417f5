"""RL baselines with stable-baselines3 (and sb3-contrib): training runs and trained agents.

``bot train --algo ppo --env bot_env/Scenario1-v0 --timesteps 100000 --seed 0`` writes
``runs/<algo>/<env>/<seed>/`` with:

* ``model.zip`` (the final model) and ``best_model.zip`` (best on the held-out evaluation
  seeds), ``vecnormalize.pkl`` when observations/rewards are normalized;
* ``config.yaml``, the resolved hyperparameters, and ``run.json`` (command, seed, steps, wall
  time, library versions);
* ``learning_curve.csv``: mean evaluation reward and cost per evaluation;
* ``tb/``: TensorBoard logs, when ``tensorboard`` is installed.

Hyperparameters come from zoo-style YAML files, ``configs/agents/<algo>.yaml``, keyed by env id
with a ``default:`` entry, parsed with ``yaml.safe_load`` (no ``eval``): ``policy_kwargs`` is
a plain mapping (``net_arch``, ``activation_fn`` by name). Torch runs with one thread: on 2
cores the default of 2 threads made small-network PPO several times slower.

A trained model plugs into evaluation as ``--agent ppo:runs/ppo/.../model.zip``.
"""

from __future__ import annotations

import csv
import functools
import importlib.util
import json
import platform
import sys
import time
from importlib import metadata
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

from agents.base import Agent
from bot_env.paths import config_dir
from bot_env.validation import ConfigError, fail

ALGOS = ("ppo", "dqn", "a2c", "maskable_ppo", "recurrent_ppo")
EVAL_SEED_OFFSET = 1_000_000  # evaluation seeds are disjoint from training seeds
RUN_KEYS = {"n_envs", "normalize", "eval_freq", "eval_episodes", "policy"}
ACTIVATIONS = ("tanh", "relu", "elu", "leaky_relu")


def algo_class(algo: str):
    """The SB3 / sb3-contrib class of an algorithm name."""
    if algo not in ALGOS:
        raise fail("algo", algo, f"one of {list(ALGOS)}")
    if algo in ("ppo", "dqn", "a2c"):
        import stable_baselines3 as sb3

        return {"ppo": sb3.PPO, "dqn": sb3.DQN, "a2c": sb3.A2C}[algo]
    import sb3_contrib

    return {"maskable_ppo": sb3_contrib.MaskablePPO, "recurrent_ppo": sb3_contrib.RecurrentPPO}[
        algo
    ]


def load_hyperparameters(algo: str, env_id: str, path: str | Path | None = None) -> dict:
    """The hyperparameters of ``algo`` for ``env_id``: the file's ``default`` updated by the
    entry of ``env_id`` (zoo style). Raises ConfigError for a missing file or bad YAML."""
    path = Path(path) if path else config_dir() / "agents" / f"{algo}.yaml"
    if not path.exists():
        raise fail("config", str(path), "an existing hyperparameter YAML file")
    try:
        spec = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as err:
        raise ConfigError(f"config: {path} is not valid YAML: {err}") from None
    if not isinstance(spec, dict):
        raise fail("config", path.name, "a mapping keyed by env id, with a 'default' entry")
    params = dict(spec.get("default", {}) or {})
    params.update(spec.get(env_id, {}) or {})
    return params


def _policy_kwargs(spec: dict | None) -> dict:
    """``policy_kwargs`` from YAML: activation functions by name, never evaluated."""
    if not spec:
        return {}
    import torch.nn as nn

    out = dict(spec)
    if "activation_fn" in out:
        name = out["activation_fn"]
        if name not in ACTIVATIONS:
            raise fail("policy_kwargs.activation_fn", name, f"one of {list(ACTIVATIONS)}")
        out["activation_fn"] = {
            "tanh": nn.Tanh,
            "relu": nn.ReLU,
            "elu": nn.ELU,
            "leaky_relu": nn.LeakyReLU,
        }[name]
    return out


def library_versions() -> dict[str, str]:
    """Versions of the libraries a run depends on."""
    names = ["stable-baselines3", "sb3-contrib", "torch", "gymnasium", "numpy", "bot_env"]
    out = {"python": platform.python_version()}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


class _TqdmCallback:
    """A tqdm progress bar over training steps (SB3's own bar needs ``rich``)."""

    @staticmethod
    def make(total: int):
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
) -> Path:
    """Train one RL baseline; returns its run folder (see the module docstring).

    ``command`` is recorded in ``run.json`` (default: this process's command line; pass it
    when the run executes in a worker, whose own command line means nothing)."""
    import torch
    from stable_baselines3.common.callbacks import EvalCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    torch.set_num_threads(1)
    cls = algo_class(algo)
    params = load_hyperparameters(algo, env_id, config_path)
    unknown_run = {k: params.pop(k) for k in list(params) if k in RUN_KEYS}
    n_envs = int(unknown_run.get("n_envs", 8))
    normalize = bool(unknown_run.get("normalize", True))
    eval_freq = int(unknown_run.get("eval_freq", 10_000))
    eval_episodes = int(unknown_run.get("eval_episodes", 10))
    policy = unknown_run.get("policy", "MlpLstmPolicy" if algo == "recurrent_ppo" else "MlpPolicy")
    run_dir = Path(out_root) / algo / env_id.replace("/", "_") / str(seed)
    run_dir.mkdir(parents=True, exist_ok=True)
    kwargs = dict(env_kwargs or {})
    if _has_tma(env_id) and "tma" not in kwargs:
        # The numba UKF equals filterpy to ~1e-8 (tests/test_tma.py) and makes the TMA
        # scenarios about 5x faster to simulate; evaluation keeps the configured kernel.
        kwargs["tma"] = {"kernel": "numba"}
    venv = make_vec_env(
        env_id, n_envs=n_envs, seed=seed, vec_env_cls=DummyVecEnv, env_kwargs=kwargs
    )
    eval_env = make_vec_env(
        env_id, n_envs=1, seed=seed + EVAL_SEED_OFFSET, vec_env_cls=DummyVecEnv, env_kwargs=kwargs
    )
    if normalize:
        venv = VecNormalize(venv, norm_obs=True, norm_reward=True, gamma=params.get("gamma", 0.99))
        eval_env = VecNormalize(eval_env, norm_obs=True, norm_reward=False, training=False)
    policy_kwargs = _policy_kwargs(params.pop("policy_kwargs", None))
    # TensorBoard logs (runs/<algo>/<env>/<seed>/tb) only when tensorboard is installed.
    tb_log = str(run_dir / "tb") if importlib.util.find_spec("tensorboard") else None
    model = cls(
        policy,
        venv,
        seed=seed,
        verbose=0,
        policy_kwargs=policy_kwargs,
        tensorboard_log=tb_log,
        **params,
    )
    callbacks = []
    if algo == "maskable_ppo":
        from sb3_contrib.common.maskable.callbacks import MaskableEvalCallback as EvalCb
    else:
        EvalCb = EvalCallback
    eval_cb = EvalCb(
        eval_env,
        n_eval_episodes=eval_episodes,
        eval_freq=max(eval_freq // n_envs, 1),
        best_model_save_path=str(run_dir),
        log_path=str(run_dir),
        deterministic=True,
        verbose=0,
    )
    callbacks.append(eval_cb)
    if progress:
        callbacks.append(_TqdmCallback.make(timesteps))
    if normalize:
        _sync_eval_normalization(eval_cb, venv)
    t0 = time.perf_counter()
    model.learn(total_timesteps=int(timesteps), callback=callbacks)
    wall = time.perf_counter() - t0
    model.save(run_dir / "model.zip")
    if normalize:
        venv.save(str(run_dir / "vecnormalize.pkl"))
    resolved = {
        "algo": algo,
        "env": env_id,
        "policy": policy,
        "n_envs": n_envs,
        "normalize": normalize,
        "eval_freq": eval_freq,
        "eval_episodes": eval_episodes,
        "hyperparameters": {**params, "policy_kwargs": _plain(policy_kwargs)},
    }
    (run_dir / "config.yaml").write_text(yaml.safe_dump(resolved, sort_keys=False))
    _write_learning_curve(run_dir)
    info = {
        "command": command if command is not None else " ".join(sys.argv),
        "algo": algo,
        "env": env_id,
        "env_kwargs": kwargs,
        "seed": seed,
        "timesteps": int(timesteps),
        "wall_time_s": wall,
        "versions": library_versions(),
    }
    (run_dir / "run.json").write_text(json.dumps(info, indent=2))
    return run_dir


def _has_tma(env_id: str) -> bool:
    from bot_env.registration import SCENARIO_IDS
    from bot_env.scenario import read_scenario_dict

    name = SCENARIO_IDS.get(env_id)
    return bool(name and read_scenario_dict(name).get("tma"))


def _plain(policy_kwargs: dict) -> dict:
    return {k: (v.__name__ if isinstance(v, type) else v) for k, v in policy_kwargs.items()}


def _sync_eval_normalization(eval_cb, train_env) -> None:
    """Give the evaluation env the training env's running observation statistics."""
    from stable_baselines3.common.vec_env import sync_envs_normalization

    original = eval_cb._on_step

    def on_step() -> bool:
        sync_envs_normalization(train_env, eval_cb.eval_env)
        return original()

    eval_cb._on_step = on_step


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


def _stats_paths(model_path: Path) -> tuple[Path, Path]:
    """Where a model's VecNormalize statistics may be, in order: ``models/<algo>/<env>/
    <seed>.vecnormalize.pkl`` beside ``<seed>.zip``, or a `bot train` run's
    ``vecnormalize.pkl``."""
    return (
        model_path.parent / f"{model_path.stem}.vecnormalize.pkl",
        model_path.parent / "vecnormalize.pkl",
    )


@functools.lru_cache(maxsize=64)
def _load_policy(algo: str, path_str: str, stamps: tuple) -> tuple[Any, tuple | None]:
    """The SB3 model at ``path_str`` and its observation statistics ``(obs_rms, clip_obs,
    epsilon)`` (or None), loaded once per process and file version (``stamps``: mtime and
    size of the model and of its statistics files): a deterministic policy holds no
    per-episode state, so every :class:`RLAgent` on the same files can share it."""
    import torch

    torch.set_num_threads(1)
    path = Path(path_str)
    cls = algo_class(algo)
    try:
        model = cls.load(str(path), device="cpu")
    except Exception as err:  # zip/pickle/torch errors all mean "not a model"
        raise ConfigError(
            f"model: {path} could not be loaded as a {algo} model ({type(err).__name__}: {err})"
        ) from None
    stats_path = next((q for q in _stats_paths(path) if q.exists()), None)
    if stats_path is None:
        return model, None
    import pickle

    with open(stats_path, "rb") as fh:
        vn = pickle.load(fh)
    return model, (vn.obs_rms, vn.clip_obs, vn.epsilon)


class RLAgent(Agent):
    """A trained SB3 policy as an :class:`Agent` (same evaluation path as the planners).

    Parameters
    ----------
    env : gym.Env
        The env to act in.
    path : str or Path
        ``model.zip`` (or ``best_model.zip``) of a run, whose ``vecnormalize.pkl`` is read
        from the same folder, or ``models/<algo>/<env>/<seed>.zip`` with its
        ``<seed>.vecnormalize.pkl``.
    algo : str
        The algorithm (``ppo``, ``dqn``, ...).
    """

    def __init__(self, env: gym.Env, path: str | Path, algo: str, seed: int = 0) -> None:
        super().__init__(env, seed)
        path = Path(path)
        if not path.exists():
            raise fail("model", str(path), "an existing model.zip from `bot train`")
        # cache key: the model's and its statistics' file versions
        stamps = tuple(
            (q.stat().st_mtime_ns, q.stat().st_size) if q.exists() else None
            for q in (path, *_stats_paths(path))
        )
        self.model, stats = _load_policy(algo, str(path.resolve()), stamps)
        self.algo = algo
        self.name = f"{algo}:{path.parent.name}/{path.stem}"
        self.obs_rms = None
        if stats is not None:
            self.obs_rms, self.clip_obs, self.epsilon = stats
        self._lstm_state = None

    def reset(self) -> None:
        super().reset()
        self._lstm_state = None
        self._start = True

    def act(self) -> int:
        obs = self.env.observation()
        if self.obs_rms is not None:
            obs = np.clip(
                (obs - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + self.epsilon),
                -self.clip_obs,
                self.clip_obs,
            ).astype(np.float32)
        kwargs: dict[str, Any] = {"deterministic": True}
        if self.algo == "maskable_ppo":
            kwargs["action_masks"] = self.env.action_masks()
        if self.algo == "recurrent_ppo":
            kwargs["state"] = self._lstm_state
            kwargs["episode_start"] = np.array([self._start])
            self._start = False
        action, state = self.model.predict(obs, **kwargs)
        if self.algo == "recurrent_ppo":
            self._lstm_state = state
        return int(action)
