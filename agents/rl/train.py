"""``bot train``: one training run of an RL baseline into a new run folder.

``bot train --algo ppo --env bot_env/Scenario1-v0 -n 100000 --seed 0`` writes a new folder
``runs/<algo>/<env>/<seed>/`` - or ``<seed>_2``, ``<seed>_3``, ... when that seed already has
runs (:func:`new_run_dir`: a run never overwrites another) - with:

* ``model.zip`` and ``vecnormalize.pkl``: the final model and its VecNormalize statistics;
* ``best_model.zip`` and ``best_model.vecnormalize.pkl``: the model that scored best on the
  held-out evaluation episodes, with the statistics it was evaluated with (saved at the same
  moment: :class:`SaveStatistics`), so that ``bot eval --agent ppo:.../best_model.zip``
  normalizes as the selection did;
* ``rl_model_<N>_steps.zip`` with ``rl_model_vecnormalize_<N>_steps.pkl`` every
  ``--save-freq`` steps (SB3's ``CheckpointCallback``);
* ``config.yaml``: the run's hyperparameters as an rl-zoo3 entry keyed by the env id (reusable
  as ``bot train --config`` and rl-zoo3's ``-conf``: the same hyperparameters);
* ``run.json``: command, options, seed, steps, wall time, library versions (written when the
  run starts, completed when it ends);
* ``learning_curve.csv``: per evaluation, the steps, mean and std episode reward, and the mean
  and std over episodes of the episode's mean stage cost in dB per step (``info["cost"]``);
* ``evaluations.npz`` (SB3's EvalCallback) and ``tb/`` (TensorBoard, on by default).

Training goes through SB3's own machinery: ``EvalCallback`` (or sb3-contrib's
``MaskableEvalCallback``), which copies the training env's VecNormalize statistics to the
evaluation env before each evaluation, ``CheckpointCallback``, ``progress_bar=True`` and SB3's
logger (rewards, losses and fps to stdout at ``verbose`` 1). The one extension is
:class:`CostEvalCallback`, which reads each evaluation step's cost through the hook SB3's
EvalCallback passes to ``evaluate_policy`` for the success rate.

Hyperparameters come from :mod:`agents.rl.hyperparameters`. Torch runs with one thread: on 2
cores the default of 2 threads made small-network PPO several times slower. A trained model
plugs into evaluation as ``--agent ppo:runs/ppo/.../model.zip`` (:mod:`agents.rl.policy`).
"""

from __future__ import annotations

import csv
import functools
import importlib.util
import json
import math
import re
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback

from agents.rl.algorithms import algo_class, library_versions
from agents.rl.hyperparameters import (
    EVAL_SEED_OFFSET,
    RunSettings,
    algorithm_arguments,
    check_hyperparameters,
    hyperparameter_file,
    load_hyperparameters,
    split_run_settings,
    zoo_entry,
)
from bot_env.validation import ConfigError, as_int, fail

#: SB3's default ``log_interval`` except DQN's: 4 episodes would print a table every 160 steps
LOG_INTERVALS = {"dqn": 100}
CURVE_FIELDS = ["timesteps", "mean_reward", "std_reward", "mean_cost", "std_cost"]
_RUN_ID = re.compile(r"(\d+)(?:_(\d+))?")
#: the env's warning for a replaced infeasible action (PPO, DQN, A2C: no masks)
_INFEASIBLE = r"BOT(Vector)?Env: action .* is infeasible"


# ---------------------------------------------------------------------------- envs
def training_env_kwargs(env_id: str, env_kwargs: dict[str, Any] | None) -> dict[str, Any]:
    """The env overrides of a training run: the user's, plus the numba UKF with TMA.

    The numba UKF equals filterpy to ~1e-8 (tests/bot_env/tma/test_tma.py) and makes the TMA
    scenarios about 5x faster to simulate; evaluation keeps the configured kernel.
    """
    from bot_env.registration import ALL_SCENARIO_IDS
    from bot_env.scenario import read_scenario_dict

    kwargs = dict(env_kwargs or {})
    name = ALL_SCENARIO_IDS.get(env_id)
    if name and read_scenario_dict(name).get("tma") and "tma" not in kwargs:
        kwargs["tma"] = {"kernel": "numba"}
    return kwargs


def check_env_kwargs(env_id: str, env_kwargs: dict[str, Any]) -> None:
    """Validate scenario overrides against the scenario file, before any env is built.

    The keys that are BOTEnv's own arguments (its signature: ``field_cache``, ...) are left
    to BOTEnv; the rest is merged into the scenario and validated (no TL field is computed).
    Raises ConfigError naming the field.
    """
    import inspect

    from bot_env.envs.bot_env import BOTEnv
    from bot_env.registration import ALL_SCENARIO_IDS
    from bot_env.scenario import load_scenario

    params = inspect.signature(BOTEnv.__init__).parameters
    own = {n for n, p in params.items() if p.kind == p.POSITIONAL_OR_KEYWORD} - {"self"}
    if env_kwargs.get("render_mode") is not None:
        raise fail("env_kwargs: render_mode", env_kwargs["render_mode"], "None for training")
    overrides = {k: v for k, v in env_kwargs.items() if k not in own}
    if env_id in ALL_SCENARIO_IDS:
        try:
            load_scenario(ALL_SCENARIO_IDS[env_id], overrides or None)
        except ConfigError as err:
            raise ConfigError(f"env_kwargs: {err}") from None


def make_bot_env(env_id: str, **kwargs: Any) -> Any:
    """``gym.make(env_id, **kwargs)`` in any process (importing ``bot_env`` registers the ids).

    A module-level function, so that SB3's SubprocVecEnv can send it to its workers (the
    env's infeasible-action warnings are off there, as in the training process).
    """
    import gymnasium as gym

    import bot_env  # noqa: F401

    # the worker's copy of the filter train() sets around learn()
    warnings.filterwarnings("ignore", message=_INFEASIBLE, category=RuntimeWarning)
    return gym.make(env_id, **kwargs)


def training_vec_env(env_id: str, seed: int, settings: RunSettings, kwargs: dict) -> Any:
    """The training VecEnv: BOTEnvs in SB3's DummyVecEnv or SubprocVecEnv, or the native one.

    ``n_envs`` envs; either way env ``i`` starts from seed ``seed + i`` (SB3's convention)
    and continues its own generator at later resets. The native one
    (:class:`~bot_env.envs.vector_env.BOTVectorEnv` through
    :class:`~agents.rl.vec_adapter.SB3VecEnv`, with SB3's VecMonitor for the episode
    statistics) steps the episodes as arrays: the same episodes, many times faster.
    SubprocVecEnv steps each BOTEnv in its own process.
    """
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    if settings.vec == "dummy":
        return make_vec_env(
            env_id, n_envs=settings.n_envs, seed=seed, vec_env_cls=DummyVecEnv, env_kwargs=kwargs
        )
    if settings.vec == "subproc":
        return make_vec_env(
            functools.partial(make_bot_env, env_id),
            n_envs=settings.n_envs,
            seed=seed,
            vec_env_cls=SubprocVecEnv,
            env_kwargs=kwargs,
        )
    from agents.rl.vec_adapter import SB3VecEnv
    from bot_env.envs.vector_env import BOTVectorEnv
    from bot_env.registration import ALL_SCENARIO_IDS

    native = BOTVectorEnv(ALL_SCENARIO_IDS[env_id], num_envs=settings.n_envs, **kwargs)
    venv = VecMonitor(SB3VecEnv(native, info_keys=()))
    venv.seed(seed)
    return venv


def _vec_normalize(venv: Any, settings: RunSettings, gamma: float) -> Any:
    """``venv`` in a training VecNormalize (SB3's defaults updated by the entry's options)."""
    from stable_baselines3.common.vec_env import VecNormalize

    options = {"norm_obs": True, "norm_reward": True, **settings.normalize_kwargs}
    return VecNormalize(venv, gamma=gamma, **options)


def normalized_training_env(
    env_id: str, seed: int, settings: RunSettings, kwargs: dict, gamma: float
) -> Any:
    """The training VecEnv of a run (see :func:`training_vec_env`), normalized if asked.

    In ``VecNormalize`` (observations and rewards, discounted with ``gamma``) when
    ``settings.normalize``.
    """
    venv = training_vec_env(env_id, seed, settings, kwargs)
    return _vec_normalize(venv, settings, gamma) if settings.normalize else venv


def evaluation_env(env_id: str, seed: int, settings: RunSettings, kwargs: dict) -> Any:
    """The held-out evaluation VecEnv: one BOTEnv, seeded ``EVAL_SEED_OFFSET + seed``.

    Wrapped like the training env, as SB3's normalization sync walks both wrapper chains
    together: a VecMonitor when training on the native vector env, and a VecNormalize that
    does not update its statistics nor normalize rewards (EvalCallback copies the training
    statistics into it before each evaluation).
    """
    import gymnasium as gym
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor, VecNormalize

    eval_env: Any
    if settings.vec == "native":
        eval_env = VecMonitor(DummyVecEnv([lambda: gym.make(env_id, **kwargs)]))
        eval_env.seed(seed + EVAL_SEED_OFFSET)
    else:
        eval_env = make_vec_env(
            env_id,
            n_envs=1,
            seed=seed + EVAL_SEED_OFFSET,
            vec_env_cls=DummyVecEnv,
            env_kwargs=kwargs,
        )
    if settings.normalize:
        options = {"norm_obs": True, **settings.normalize_kwargs, "norm_reward": False}
        eval_env = VecNormalize(eval_env, training=False, **options)
    return eval_env


# ---------------------------------------------------------------------------- the model
def make_model(
    algo: str,
    venv: Any,
    seed: int,
    settings: RunSettings,
    params: dict[str, Any],
    pk: dict[str, Any],
    tensorboard_log: str | None = None,
    verbose: int = 0,
) -> Any:
    """The SB3 / sb3-contrib model of a run on ``venv`` (``params`` without policy_kwargs).

    ``params`` as the file holds them: ``lin_<x>`` schedules and ``train_freq`` lists are
    converted (:func:`~agents.rl.hyperparameters.algorithm_arguments`).
    """
    return algo_class(algo)(
        settings.policy,
        venv,
        seed=seed,
        verbose=verbose,
        policy_kwargs=pk,
        tensorboard_log=tensorboard_log,
        **algorithm_arguments(params),
    )


def _continued_model(
    algo: str,
    path: Path,
    raw_venv: Any,
    settings: RunSettings,
    params: dict[str, Any],
    seed: int,
    tensorboard_log: str | None,
    verbose: int,
) -> tuple[Any, Any]:
    """A saved model on a new training env, with its own VecNormalize statistics.

    As rl-zoo3's ``_load_pretrained_agent``: the algorithm's arguments of the run (not the
    policy, which the file fixes) are set on the loaded model. Returns ``(model, venv)``.
    """
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.rl.policy import statistics_file

    stats = statistics_file(path)
    if stats is not None and not settings.normalize:
        raise fail(
            "normalize",
            False,
            f"true: {path} was trained on normalized observations ({stats.name})",
        )
    if settings.normalize and stats is None:
        raise ConfigError(
            f"trained-agent: {path} has no VecNormalize statistics beside it; allowed: a model "
            "saved with its statistics (model.zip with vecnormalize.pkl, best_model.zip with "
            "best_model.vecnormalize.pkl), or --hyperparams normalize:False if it was trained "
            "without them"
        )
    venv = raw_venv
    if stats is not None:
        try:
            venv = VecNormalize.load(str(stats), raw_venv)
        except Exception as err:  # pickle errors, statistics of another shape
            msg = " ".join(str(err).split())
            raise ConfigError(
                f"trained-agent: its statistics {stats} could not be loaded "
                f"({type(err).__name__}: {msg}); allowed: the statistics saved with {path}"
            ) from None
        venv.training = True
    kwargs = algorithm_arguments(params)
    try:
        model = algo_class(algo).load(
            str(path),
            env=venv,
            device="cpu",
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            **kwargs,
        )
    except ConfigError:
        raise
    except Exception as err:  # zip/pickle/torch errors, spaces of another env
        msg = " ".join(str(err).split())
        raise ConfigError(
            f"trained-agent: {path} could not be loaded as a {algo} model on this env "
            f"({type(err).__name__}: {msg}); allowed: a model.zip of `bot train --algo {algo}` "
            "on the same env"
        ) from None
    if hasattr(model, "learning_starts"):  # off-policy: SB3 saves no replay buffer in the zip
        # The loaded model's buffer is empty and it is past learning_starts, so it would
        # update from its first few transitions; warm the buffer up again first, as a new run
        # does (rl-zoo3 saves and reloads the buffer instead: it is 100k transitions here).
        model.learning_starts = int(model.num_timesteps) + int(model.learning_starts)
    model.set_random_seed(seed)
    return model, venv


def training_steps(model: Any, requested: int) -> int:
    """The steps a ``learn(requested)`` call trains: whole rollouts, counted from now.

    SB3 stops at the end of the rollout that reaches ``requested`` (PPO, A2C, RecurrentPPO:
    ``n_steps * n_envs`` steps; DQN: ``train_freq * n_envs`` for a ``train_freq`` in steps), so
    ``requested`` is rounded up to whole rollouts: what is trained anyway, and the total of a
    progress bar that then ends at its total. A ``train_freq`` in episodes is left as asked.
    """
    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
    from stable_baselines3.common.type_aliases import TrainFrequencyUnit

    n_envs = int(model.n_envs)
    if isinstance(model, OnPolicyAlgorithm):
        unit = int(model.n_steps) * n_envs
    else:
        freq = model.train_freq
        if freq.unit != TrainFrequencyUnit.STEP:
            return int(requested)
        unit = int(freq.frequency) * n_envs
    return math.ceil(int(requested) / unit) * unit


# ---------------------------------------------------------------------------- callbacks
class _CostMixin:
    """An EvalCallback that also collects each evaluation episode's mean cost (dB per step).

    SB3's EvalCallback passes ``_log_success_callback`` to ``evaluate_policy``, which calls it
    after every step of every evaluation env with the step's ``info`` (its hook for the success
    rate); extending that hook reads ``info["cost"]`` without copying the evaluation loop.
    ``episode_costs`` holds the last evaluation's episodes; ``eval/mean_cost`` is recorded in
    SB3's logger before EvalCallback dumps its ``eval/`` values.

    With ``replay_seed`` set, the evaluation env is re-seeded with it before every evaluation,
    so each evaluation plays the same held-out episodes (same target paths and noise; SB3
    otherwise carries the env's random stream on, and each point of the curve sees new
    episodes): the differences between points of the learning curve are paired, and its
    tail's slope is measured without the episodes' spread (docs/rl.md: how wide the trend's
    interval was without it).
    """

    n_calls: int
    logger: Any
    episode_costs: list[float]
    eval_freq: int
    eval_env: Any
    replay_seed: int | None = None

    def _on_step(self) -> bool:
        evaluates = self.eval_freq > 0 and self.n_calls % self.eval_freq == 0
        if evaluates and self.replay_seed is not None:
            self.eval_env.seed(self.replay_seed)
        return bool(super()._on_step())  # type: ignore[misc]

    def _log_success_callback(self, locals_: dict[str, Any], globals_: dict[str, Any]) -> None:
        super()._log_success_callback(locals_, globals_)  # type: ignore[misc]
        if getattr(self, "_cost_call", None) != self.n_calls:  # a new evaluation
            self._cost_call = self.n_calls
            self.episode_costs = []
            self._sums: dict[int, tuple[float, int]] = {}
        i = int(locals_["i"])
        total, steps = self._sums.get(i, (0.0, 0))
        total, steps = total + float(locals_["info"]["cost"]), steps + 1
        if locals_["done"]:
            self.episode_costs.append(total / steps)
            self._sums[i] = (0.0, 0)
            self.logger.record("eval/mean_cost", float(np.mean(self.episode_costs)))
        else:
            self._sums[i] = (total, steps)


class CostEvalCallback(_CostMixin, EvalCallback):
    """SB3's ``EvalCallback`` that also collects the episodes' costs (:class:`_CostMixin`)."""


@functools.cache
def _maskable_cost_eval_callback() -> type:
    from sb3_contrib.common.maskable.callbacks import MaskableEvalCallback

    return type("MaskableCostEvalCallback", (_CostMixin, MaskableEvalCallback), {})


def eval_callback_class(algo: str) -> type:
    """:class:`CostEvalCallback`, or its twin on sb3-contrib's MaskableEvalCallback."""
    return _maskable_cost_eval_callback() if algo == "maskable_ppo" else CostEvalCallback


class SaveStatistics(BaseCallback):
    """Saves the training VecNormalize statistics to ``path`` when called.

    EvalCallback's ``callback_on_new_best``: ``best_model.vecnormalize.pkl`` is saved right
    after ``best_model.zip``, with the statistics that evaluation used (EvalCallback copied
    them from the training env just before). rl-zoo3 has the same callback
    (``SaveVecNormalizeCallback``), but saves to the one ``vecnormalize.pkl`` that the final
    model's statistics then overwrite.
    """

    def __init__(self, path: Path) -> None:
        super().__init__()
        self.path = Path(path)

    def _on_step(self) -> bool:
        vecnorm = self.model.get_vec_normalize_env()
        if vecnorm is not None:
            vecnorm.save(str(self.path))
        return True


class LearningCurve(BaseCallback):
    """EvalCallback's ``callback_after_eval``: a ``learning_curve.csv`` row and a line.

    The row (:data:`CURVE_FIELDS`) is appended after every evaluation, so an interrupted run
    keeps its curve; at ``verbose`` >= 1 the evaluation is printed in one line.
    """

    def __init__(self, path: Path, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.path = Path(path)
        self.best = -np.inf

    def _on_step(self) -> bool:
        parent: Any = self.parent
        rewards = np.asarray(parent.evaluations_results[-1], dtype=float)
        costs = np.asarray(getattr(parent, "episode_costs", []), dtype=float)
        row = {
            "timesteps": int(parent.evaluations_timesteps[-1]),
            "mean_reward": float(rewards.mean()),
            "std_reward": float(rewards.std()),
            "mean_cost": float(costs.mean()) if costs.size else float("nan"),
            "std_cost": float(costs.std()) if costs.size else float("nan"),
        }
        with open(self.path, "a", newline="") as fh:
            csv.DictWriter(fh, fieldnames=CURVE_FIELDS).writerow(row)
        best = row["mean_reward"] > self.best  # EvalCallback's rule for best_model.zip
        self.best = max(self.best, row["mean_reward"])
        if self.verbose >= 1:
            print(
                f"eval at {row['timesteps']} steps: mean cost {row['mean_cost']:.2f} "
                f"± {row['std_cost']:.2f} dB/step, reward {row['mean_reward']:.2f} ± "
                f"{row['std_reward']:.2f} over {rewards.size} held-out episodes"
                + (" (new best: best_model.zip)" if best else ""),
                flush=True,
            )
        return True


def _callbacks(
    algo: str,
    eval_env: Any,
    settings: RunSettings,
    run_dir: Path,
    save_freq: int,
    verbose: int,
    eval_seed: int | None = None,
) -> list[Any]:
    """The evaluation callback (with its best-model statistics and curve) and checkpoints.

    ``eval_seed``: every evaluation replays the episodes of this seed (:class:`_CostMixin`).
    """
    from stable_baselines3.common.callbacks import CheckpointCallback

    out: list[Any] = []
    if settings.eval_freq > 0:
        best_stats = SaveStatistics(run_dir / "best_model.vecnormalize.pkl")
        evaluation = eval_callback_class(algo)(
            eval_env,
            callback_on_new_best=best_stats if settings.normalize else None,
            callback_after_eval=LearningCurve(run_dir / "learning_curve.csv", verbose),
            n_eval_episodes=settings.eval_episodes,
            eval_freq=max(settings.eval_freq // settings.n_envs, 1),
            best_model_save_path=str(run_dir),
            log_path=str(run_dir),
            deterministic=True,
            verbose=0,
        )
        evaluation.replay_seed = eval_seed
        out.append(evaluation)
    if save_freq > 0:
        out.append(
            CheckpointCallback(
                save_freq=max(save_freq // settings.n_envs, 1),
                save_path=str(run_dir),
                name_prefix="rl_model",
                save_vecnormalize=settings.normalize,
                verbose=min(verbose, 1),
            )
        )
    return out


# ---------------------------------------------------------------------------- run folders
def run_folder(out_root: str | Path, algo: str, env_id: str) -> Path:
    """``<out_root>/<algo>/<env>/``: the folder of a run's seeds (``/`` in the id as ``_``)."""
    return Path(out_root) / algo / env_id.replace("/", "_")


def new_run_dir(out_root: str | Path, algo: str, env_id: str, seed: int) -> Path:
    """A new, empty run folder for ``seed``: never one a run already has.

    ``<seed>/`` for the seed's first run (the layout of every earlier ``bot train``), then
    ``<seed>_2/``, ``<seed>_3/``, ...: one more than the largest taken (as rl-zoo3 numbers
    ``<env>_<k>``). Created here (``mkdir`` without ``exist_ok``), so two runs started at once
    never share a folder.
    """
    parent = run_folder(out_root, algo, env_id)
    parent.mkdir(parents=True, exist_ok=True)
    while True:
        taken = [0]
        for p in parent.iterdir():
            m = _RUN_ID.fullmatch(p.name)
            if m and int(m.group(1)) == seed:
                taken.append(int(m.group(2) or 1))
        k = max(taken) + 1
        path = parent / (str(seed) if k == 1 else f"{seed}_{k}")
        try:
            path.mkdir()
        except FileExistsError:  # another run took it: look again
            continue
        return path


# ---------------------------------------------------------------------------- a run
def _parent_entry(path: Path, algo: str, env_id: str) -> tuple[dict[str, Any], str] | None:
    """The hyperparameter entry a saved model was trained with, if its run folder has one.

    ``config.yaml`` of a ``bot train`` run, or ``<env>/config.yml`` of an rl-zoo3 run (with
    rl-zoo3's defaults, 1 env and no normalization, where it is silent).
    """
    from agents.rl.zoo import load_zoo_yaml, zoo_run_files

    own = path.parent / "config.yaml"
    if own.is_file():
        return load_hyperparameters(algo, env_id, own), str(own)
    files = zoo_run_files(path)
    if files is not None and files[1].is_file():
        entry = load_zoo_yaml(files[1])
        if not isinstance(entry, dict):
            raise fail(f"trained-agent: {files[1]}", entry, "rl-zoo3's saved hyperparameters")
        entry.setdefault("n_envs", 1)
        entry.setdefault("normalize", False)
        return entry, str(files[1])
    return None


def _check_parent(path: Path, algo: str, env_id: str) -> Any:
    """The run record of a model to continue; its algorithm and env must be this run's."""
    from agents.rl.policy import model_run_record

    if not path.is_file():
        raise fail("trained-agent", str(path), "an existing model .zip (model.zip of a run)")
    record = model_run_record(path)
    if record is not None:
        if record.algo != algo:
            raise fail("trained-agent", str(path), f"a {algo} model (it is {record.algo})")
        if record.env != env_id:
            raise fail("trained-agent", str(path), f"a model of {env_id} (it is of {record.env})")
    return record


def _silent_defaults(entry: dict[str, Any], source: str, verbose: int) -> None:
    """Say where an entry relies on a default that differs from rl-zoo3's."""
    if verbose < 1:
        return
    for key, ours, zoos in (("n_envs", 8, 1), ("normalize", True, False)):
        if key not in entry:
            print(f"note: {source} sets no {key}: bot train uses {ours} (rl-zoo3: {zoos})")


def train(
    algo: str,
    env_id: str,
    timesteps: int | None = None,
    seed: int | None = 0,
    out_root: str | Path = "runs",
    config_path: str | Path | None = None,
    progress: bool = True,
    env_kwargs: dict[str, Any] | None = None,
    command: str | None = None,
    overrides: dict[str, Any] | None = None,
    *,
    hyperparams: dict[str, Any] | None = None,
    verbose: int = 0,
    save_freq: int = -1,
    tensorboard_log: str | Path | bool | None = True,
    trained_agent: str | Path | None = None,
    log_interval: int | None = None,
) -> Path:
    """Train one RL baseline into a new run folder; returns it (see the module docstring).

    Parameters
    ----------
    algo : str
        One of :data:`~agents.rl.algorithms.ALGOS`.
    env_id : str
        A registered env id.
    timesteps : int or None
        Training steps, rounded up to whole rollouts (:func:`training_steps`); None: the
        entry's ``n_timesteps``.
    seed : int or None
        Training envs reset with ``seed .. seed + n_envs - 1``, the evaluation env with
        ``EVAL_SEED_OFFSET + seed``; None: 0, or the seed of the run of ``trained_agent``.
    out_root : str or Path
        Root of the run folders (:func:`new_run_dir`).
    config_path : str or Path or None
        Hyperparameter file (default: the run of ``trained_agent``'s own, else
        ``configs/agents/<algo>.yaml``).
    progress : bool
        SB3's progress bar (``progress_bar=True``; it needs ``rich``).
    env_kwargs : dict or None
        Scenario overrides, over the entry's ``env_kwargs``.
    command : str or None
        Recorded in ``run.json`` (default: this process's command line; pass it when the run
        executes in a worker, whose own command line means nothing).
    overrides : dict or None
        Update the entry (run settings such as ``vec``, ``n_envs``, ``eval_freq``,
        ``eval_episodes`` included) before anything is built.
    hyperparams : dict or None
        Update the entry after ``overrides``, named ``--hyperparams`` in error messages.
    verbose : int
        0: quiet; 1: SB3's logger on stdout (rewards, losses, fps) and a line per evaluation;
        2: SB3's debug output too.
    save_freq : int
        A checkpoint every ``save_freq`` steps (<= 0: none).
    tensorboard_log : str, Path, bool or None
        True: TensorBoard logs in the run's ``tb/``; a folder: there; False/None/``""``: none.
    trained_agent : str or Path or None
        A model to continue training (with its own VecNormalize statistics); the new run
        counts its steps from the model's.
    log_interval : int or None
        SB3's ``log_interval`` (None: :data:`LOG_INTERVALS`, else SB3's default).

    Raises
    ------
    ConfigError
        One line naming the option, file or key, before any env is built or file written.
    """
    import torch

    torch.set_num_threads(1)
    algo_class(algo)  # an unknown algorithm fails before anything is written
    parent = Path(trained_agent) if trained_agent else None
    record = _check_parent(parent, algo, env_id) if parent is not None else None
    if seed is None:
        seed = record.seed if record is not None else 0
    seed = as_int(seed, "seed", ge=0)
    found = _parent_entry(parent, algo, env_id) if parent and not config_path else None
    if found is not None:
        entry, source = found
    else:
        entry = load_hyperparameters(algo, env_id, config_path)
        source = str(hyperparameter_file(algo, config_path))
    _silent_defaults(entry, source, verbose)
    cli = dict(hyperparams or {})
    loaded = {**entry, **(overrides or {}), **cli}
    settings, params = split_run_settings(algo, loaded)
    # names and types against the constructors, before any env is built or file written
    check_hyperparameters(algo, settings, params, source, overrides=cli.keys())
    steps = timesteps if timesteps is not None else settings.n_timesteps
    if steps is None:
        raise fail(
            "n-timesteps",
            None,
            f"-n/--n-timesteps N, or n_timesteps in the entry of {env_id} in {source}",
        )
    steps = as_int(steps, "n-timesteps", ge=1)
    user_env_kwargs = {**settings.env_kwargs, **(env_kwargs or {})}
    check_env_kwargs(env_id, user_env_kwargs)
    tb_dir = _tensorboard_dir(tensorboard_log)
    progress = progress and _progress_bar_available()
    if log_interval is None:
        log_interval = LOG_INTERVALS.get(algo)

    run_dir = new_run_dir(out_root, algo, env_id, seed)
    kwargs = training_env_kwargs(env_id, user_env_kwargs)
    settings = _with_env_kwargs(settings, user_env_kwargs)
    config = {env_id: zoo_entry(settings, params, steps, loaded.get("normalize"))}
    text = _config_header(source) + yaml.safe_dump(config, sort_keys=False)
    (run_dir / "config.yaml").write_text(text)
    (run_dir / "learning_curve.csv").write_text(",".join(CURVE_FIELDS) + "\n")
    info: dict[str, Any] = {
        "command": command if command is not None else " ".join(sys.argv),
        "algo": algo,
        "env": env_id,
        "env_kwargs": kwargs,
        "seed": seed,
        "n_envs": settings.n_envs,
        "normalize": settings.normalize,
        "options": {
            "vec": settings.vec,
            "eval_freq": settings.eval_freq,
            "eval_episodes": settings.eval_episodes,
            "save_freq": save_freq,
            "hyperparameters": source,
        },
        "trained_agent": str(parent) if parent else None,
        "timesteps_requested": steps,
        "finished": False,
        "versions": library_versions(),
    }
    _write_json(run_dir / "run.json", info)

    gamma = float(params.get("gamma", 0.99))
    tb = None if tb_dir is None else str(run_dir / "tb" if tb_dir == "run" else tb_dir)
    # SB3 logs into <tb>/<name>_<k>: the algorithm in the run's tb/, else the run named
    tb_name = algo_class(algo).__name__
    if tb_dir not in (None, "run"):
        tb_name = f"{algo}_{env_id.replace('/', '_')}_{run_dir.name}"
    if parent is None:
        venv = normalized_training_env(env_id, seed, settings, kwargs, gamma)
        pk = _policy_kwargs(params)
        model = make_model(algo, venv, seed, settings, params, pk, tb, verbose)
    else:
        raw = training_vec_env(env_id, seed, settings, kwargs)
        model, venv = _continued_model(algo, parent, raw, settings, params, seed, tb, verbose)
    eval_env = evaluation_env(env_id, seed, settings, kwargs)
    callbacks = _callbacks(
        algo, eval_env, settings, run_dir, save_freq, verbose, seed + EVAL_SEED_OFFSET
    )
    start = int(model.num_timesteps)
    total = training_steps(model, steps)
    if verbose >= 1 and total != steps:
        print(f"{algo} trains whole rollouts: {total} steps for the {steps} asked")
    learn_kwargs: dict[str, Any] = {"log_interval": log_interval} if log_interval else {}
    if verbose >= 1 and algo != "maskable_ppo":
        print(
            f"note: {algo} has no action masks: the env replaces an infeasible action by the "
            "nearest feasible move (info['action_replaced']; its warnings are off while training)"
        )
    t0 = time.perf_counter()
    interrupted = False
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=_INFEASIBLE, category=RuntimeWarning)
            model.learn(
                total_timesteps=total,
                callback=callbacks,
                progress_bar=progress,
                reset_num_timesteps=parent is None,
                tb_log_name=tb_name,
                **learn_kwargs,
            )
    except KeyboardInterrupt:  # as rl-zoo3: keep what was trained
        interrupted = True
    wall = time.perf_counter() - t0
    model.save(run_dir / "model.zip")
    if settings.normalize:
        venv.save(str(run_dir / "vecnormalize.pkl"))
    venv.close()
    eval_env.close()
    info.update(
        timesteps=int(model.num_timesteps) - start,
        total_timesteps=int(model.num_timesteps),
        wall_time_s=wall,
        finished=not interrupted,
    )
    _write_json(run_dir / "run.json", info)
    if interrupted:
        print(f"interrupted after {info['timesteps']} steps; saved the model so far")
    return run_dir


def _policy_kwargs(params: dict[str, Any]) -> dict[str, Any]:
    from agents.rl.hyperparameters import policy_kwargs

    return policy_kwargs(params.get("policy_kwargs"))


def _with_env_kwargs(settings: RunSettings, env_kwargs: dict[str, Any]) -> RunSettings:
    from dataclasses import replace

    return replace(settings, env_kwargs=dict(env_kwargs))


def _tensorboard_dir(value: str | Path | bool | None) -> str | None:
    """``"run"`` (the run's ``tb/``), a folder, or None; tensorboard must be installed."""
    if value is None or value is False or value == "":
        return None
    if not importlib.util.find_spec("tensorboard"):
        raise fail(
            "tensorboard-log",
            "on" if value is True else str(value),
            "an install with tensorboard (pip install 'bot_env[rl]'), or --tensorboard-log '' "
            "for no TensorBoard logs",
        )
    return "run" if value is True else str(value)


def _progress_bar_available() -> bool:
    """Whether SB3's progress bar can run (it needs tqdm and rich); says so when it cannot."""
    if importlib.util.find_spec("rich") and importlib.util.find_spec("tqdm"):
        return True
    warnings.warn(
        "no progress bar: SB3's needs rich (pip install rich)", RuntimeWarning, stacklevel=3
    )
    return False


def _config_header(source: str) -> str:
    return (
        "# The hyperparameters of this run (bot train), as an rl-zoo3 entry: train again with\n"
        "# bot train --config <this file>, or rl-zoo3's -conf <this file>.\n"
        f"# From {source}, with the command line of run.json.\n"
    )


def _write_json(path: Path, info: dict[str, Any]) -> None:
    path.write_text(json.dumps(info, indent=2) + "\n")
