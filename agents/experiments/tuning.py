"""Hyperparameter tuning of an RL baseline with Optuna, in the manner of rl-zoo3.

``run_study(StudyConfig(algo="maskable_ppo", env_id="bot_env/Scenario1-v0", trials=30,
timesteps=300_000))`` (or ``python scripts/tune_rl.py ...``) searches the hyperparameters of one
algorithm on one scenario and writes, in ``<out>/<algo>/<env>/<seed>/``:

* ``study.db``: the Optuna study (SQLite). Running the same command again resumes it: the
  study is loaded (``load_if_exists``) and only the trials still missing from the budget run;
* ``trials.csv``: every trial (number, state, value, wall time, training steps, the sampled
  hyperparameters, Optuna's raw parameters and the held-out cost at each evaluation point);
* ``best.yaml``: the best trial's hyperparameters in the zoo layout of ``configs/agents/*.yaml``
  (an entry keyed by the env id, run settings ``vec: native`` and ``n_envs`` included), for
  ``load_hyperparameters(algo, env_id, "best.yaml")`` or ``bot train --config best.yaml``;
* ``study.json``: the budget (trials, steps per trial, evaluation schedule and episodes), the
  sampler and pruner settings, the search space, the seeds, library versions, every session's
  command and wall time, and a summary of the trials.

A trial. The sampler draws a point of :func:`search_space`; :func:`hyperparameters` turns it
into the algorithm's arguments, on top of the hyperparameter file's entry for the env (keys
the space does not cover, e.g. ``normalize``, come from there). The model trains through the
pieces of :mod:`agents.rl.train` (:func:`~agents.rl.train.training_env_kwargs`,
:func:`~agents.rl.train.normalized_training_env` on the native vector env, seeds ``seed ..
seed + n_envs - 1``; :func:`~agents.rl.train.make_model` with the training seed). Every
``eval_every`` training steps, and once more at the end, :class:`HeldOutEvaluation` runs the
deterministic policy on ``eval_episodes`` fixed held-out episodes, seeds ``EVAL_SEED_OFFSET +
seed`` onwards (never the comparison's 5000-5099), and reports their mean cost per step (dB,
lower is better; ``cost = -return / (reward_scale * steps)`` as in
:func:`agents.experiments.compare.learning_curve`).

Objective: minimise the held-out mean cost of the *final* policy (after ``timesteps`` steps),
over the same ``eval_episodes`` episodes for every trial (common random numbers: the trials
differ by their hyperparameters, not by their evaluation episodes). Intermediate points are
reported at the nominal steps ``k * eval_every``; Optuna's ``MedianPruner`` stops a trial whose
intermediate cost is worse than the median of the finished trials' at the same step (after
``pruner_startup_trials`` finished trials, and not before ``pruner_warmup_steps``). A trial
whose training diverges (a ``ValueError`` or ``FloatingPointError`` from torch, e.g. NaN
logits) is recorded as pruned with its error, as rl-zoo3 does.

Determinism. With one worker the study is a function of its settings: the sampler is
``TPESampler(seed=s, multivariate=True)`` with ``s`` derived from the study seed and the number
of trials already in the study (so that a resumed session does not replay the first
session's random draws), training is seeded and runs on one torch thread, the evaluation
episodes are fixed and the pruner is deterministic. A resumed study equals an uninterrupted one
up to the sampler's state at the resume point (Optuna does not store it). Not deterministic:
wall times, and anything with ``workers > 1`` (each worker has its own sampler seed, and the
trials each one sees depend on the order in which the others finish).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, replace
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
import optuna
import yaml
from optuna.distributions import (
    BaseDistribution,
    CategoricalDistribution,
    FloatDistribution,
    IntDistribution,
    distribution_to_json,
)
from optuna.trial import FrozenTrial, TrialState

from agents.rl.algorithms import library_versions
from agents.rl.hyperparameters import (
    EVAL_SEED_OFFSET,
    RUN_DEFAULTS,
    load_hyperparameters,
    split_run_settings,
)
from bot_env.registration import ALL_SCENARIO_IDS, check_env_id
from bot_env.validation import ConfigError, as_int, fail

#: the algorithms with a search space
TUNABLE_ALGOS = ("maskable_ppo", "ppo", "dqn")
PRUNERS = ("median", "none")
#: the comparison's episode seeds (configs/experiments/paper.yaml: seed 5000, 100 episodes);
#: no training or tuning evaluation seed may fall among them
COMPARISON_SEEDS = range(5000, 5100)
#: network sizes (hidden layers; SB3's PPO gives the policy and the value net one each)
NET_ARCHS: dict[str, list[int]] = {"small": [64, 64], "medium": [256, 256]}
ACTIVATIONS = ("tanh", "relu")
#: PPO rollouts ``n_steps * n_envs`` of 2**10 to 2**13 transitions (never more than a trial's
#: steps), mini-batches of 2**6 to 2**9: a power of two at most 1024 divides every rollout
ROLLOUT_POWS = (10, 13)
BATCH_POWS = (6, 9)
#: the largest ``n_envs``: a rollout of 1024 transitions leaves each env 8 steps
MAX_N_ENVS = 128
#: Optuna's heartbeat: a trial whose process died is failed after ``grace`` seconds
HEARTBEAT_S, GRACE_S = 60, 180
#: settings that must match when a study is resumed (``trials`` and ``workers`` may change)
FIXED_SETTINGS = (
    "algo",
    "env_id",
    "seed",
    "timesteps",
    "n_envs",
    "eval_episodes",
    "eval_every",
    "sampler_startup_trials",
    "pruner",
    "pruner_startup_trials",
    "pruner_warmup_steps",
    "env_kwargs",
)


@dataclass(frozen=True)
class StudyConfig:
    """The settings of a study (each field is the option ``--field-name`` of the script).

    Parameters
    ----------
    algo : str
        One of :data:`TUNABLE_ALGOS`.
    env_id : str
        A registered scenario id, e.g. ``"bot_env/Scenario1-v0"``.
    trials : int
        The budget: number of finished (complete or pruned) trials the study should hold; a
        resumed study runs only the missing ones.
    timesteps : int
        Training steps (transitions) per trial (>= 1024); PPO runs whole rollouts, so a trial
        may train up to one rollout more (its ``steps`` in ``trials.csv``).
    seed : int
        Study seed: training seeds ``seed .. seed + n_envs - 1``, evaluation seeds
        ``EVAL_SEED_OFFSET + seed ..``, and the sampler's seed.
    out : str or Path
        Root folder; the study lives in ``<out>/<algo>/<env>/<seed>/``.
    n_envs : int
        Training episodes stepped together (native vector env): a power of two from 1 to
        :data:`MAX_N_ENVS`.
    eval_episodes : int
        Held-out episodes per evaluation (50 or more for a real study).
    eval_every : int
        Training steps between intermediate evaluations (n_envs <= eval_every <= timesteps).
    workers : int
        Processes running trials at once (1: deterministic; see the module docstring).
    sampler_startup_trials : int
        Random trials before TPE models the results.
    pruner : str
        ``"median"`` (MedianPruner) or ``"none"``.
    pruner_startup_trials : int
        Finished trials before the pruner prunes.
    pruner_warmup_steps : int or None
        No pruning at evaluation points before this many steps (None: ``timesteps // 3``).
    config_path : str, Path or None
        The hyperparameter file the sampled values override (default ``configs/agents``).
    env_kwargs : dict or None
        Scenario overrides for training and evaluation (e.g. ``{"horizon_steps": 5}``).
    enqueue_best_of : sequence of str or Path
        Other studies' folders (same algorithm and search space): their best trials' values
        are the next trials of this study, in order (each once; Optuna's ``enqueue_trial``),
        so the study scores them on its own scenario, seeds and budget — e.g. scenario 1's
        optimum tried on scenario 3, or two studies' optima side by side on fresh seeds.
    """

    algo: str
    env_id: str
    trials: int
    timesteps: int
    seed: int = 0
    out: str | Path = "runs/tuning"
    n_envs: int = 64
    eval_episodes: int = 50
    eval_every: int = 50_000
    workers: int = 1
    sampler_startup_trials: int = 10
    pruner: str = "median"
    pruner_startup_trials: int = 5
    pruner_warmup_steps: int | None = None
    config_path: str | Path | None = None
    env_kwargs: dict[str, Any] | None = None
    enqueue_best_of: tuple[str | Path, ...] = ()

    def checked(self) -> StudyConfig:
        """The config validated, with ``pruner_warmup_steps`` resolved.

        Raises
        ------
        ConfigError
            Naming the option (``--n-envs``), the value and what is allowed.
        """
        if self.algo not in TUNABLE_ALGOS:
            raise fail("--algo", self.algo, f"one of {list(TUNABLE_ALGOS)}")
        check_env_id(self.env_id, "--env")
        as_int(self.trials, "--trials", ge=1)
        timesteps = as_int(self.timesteps, "--timesteps", ge=2 ** ROLLOUT_POWS[0])
        seed = as_int(self.seed, "--seed", ge=0)
        n_envs = as_int(self.n_envs, "--n-envs", ge=1, le=MAX_N_ENVS)
        if n_envs & (n_envs - 1):
            raise fail(
                "--n-envs",
                n_envs,
                f"a power of two from 1 to {MAX_N_ENVS} (rollouts n_steps * n_envs are "
                "powers of two that every sampled batch_size divides)",
            )
        episodes = as_int(self.eval_episodes, "--eval-episodes", ge=1)
        as_int(self.eval_every, "--eval-every", ge=n_envs, le=timesteps)
        as_int(self.workers, "--workers", ge=1)
        as_int(self.sampler_startup_trials, "--sampler-startup-trials", ge=0)
        if self.pruner not in PRUNERS:
            raise fail("--pruner", self.pruner, f"one of {list(PRUNERS)}")
        as_int(self.pruner_startup_trials, "--pruner-startup-trials", ge=0)
        warmup = timesteps // 3 if self.pruner_warmup_steps is None else self.pruner_warmup_steps
        warmup = as_int(warmup, "--warmup-steps", ge=0, le=timesteps)
        if self.config_path is not None and not Path(self.config_path).is_file():
            raise fail("--config", str(self.config_path), "an existing hyperparameter YAML file")
        if self.env_kwargs is not None and not isinstance(self.env_kwargs, dict):
            raise fail("env_kwargs", self.env_kwargs, "a mapping of scenario overrides or None")
        _check_seeds(seed, n_envs, episodes)
        return replace(self, pruner_warmup_steps=warmup)

    @property
    def study_dir(self) -> Path:
        """``<out>/<algo>/<env>/<seed>/``, as ``bot train`` lays out its runs."""
        return Path(self.out) / self.algo / self.env_id.replace("/", "_") / str(self.seed)

    @property
    def study_name(self) -> str:
        """The Optuna study name."""
        return f"{self.algo}:{self.env_id}:seed{self.seed}"

    @property
    def eval_seeds(self) -> list[int]:
        """The held-out episode seeds of every evaluation."""
        first = EVAL_SEED_OFFSET + int(self.seed)
        return list(range(first, first + int(self.eval_episodes)))

    def fixed_settings(self) -> dict[str, Any]:
        """The settings a resumed study must share with the stored one (plain JSON)."""
        return json.loads(json.dumps({k: getattr(self, k) for k in FIXED_SETTINGS}))


def _check_seeds(seed: int, n_envs: int, episodes: int) -> None:
    """Training and evaluation seeds must avoid the comparison's (:data:`COMPARISON_SEEDS`)."""
    lo, hi = COMPARISON_SEEDS[0], COMPARISON_SEEDS[-1]
    for first, count in ((seed, n_envs), (EVAL_SEED_OFFSET + seed, episodes)):
        if first <= hi and first + count - 1 >= lo:
            raise fail(
                "--seed",
                seed,
                f"a seed whose training seeds (seed .. seed + n_envs - 1) and evaluation seeds "
                f"({EVAL_SEED_OFFSET} + seed ..) avoid the comparison's seeds {lo}-{hi}",
            )


# ----------------------------------------------------------------------------------------------
# the search space
# ----------------------------------------------------------------------------------------------


def search_space(algo: str, n_envs: int, timesteps: int) -> dict[str, BaseDistribution]:
    """The Optuna distributions of ``algo``'s hyperparameters (see :func:`hyperparameters`).

    PPO and MaskablePPO: ``learning_rate`` log-uniform in [1e-5, 3e-3]; the rollout
    ``n_steps * n_envs = 2**rollout_pow`` transitions, 1024 to min(8192, timesteps);
    ``batch_size = 2**batch_size_pow``, 64 to 512 (divides every rollout); ``n_epochs`` in
    {3, 5, 10, 20}; ``gamma = 1 - one_minus_gamma`` and ``gae_lambda = 1 -
    one_minus_gae_lambda`` with log-uniform complements in [1e-3, 0.1] (gamma 0.9-0.999, for
    episodes of 23-40 decisions) and [1e-3, 0.2]; ``ent_coef`` log-uniform in [1e-7, 0.05]
    (the entropy of 5 or 45 actions is at most 1.6 or 3.8 nats); ``clip_range`` in {0.1, 0.2,
    0.3, 0.4}; ``max_grad_norm`` uniform in [0.3, 2]; ``net_arch`` small (64, 64) or medium
    (256, 256); ``activation_fn`` tanh or relu.

    DQN: ``learning_rate`` log-uniform in [1e-5, 3e-3]; ``batch_size`` 32 to 256 (powers of
    two); ``buffer_size`` in {5e4, 1e5, 3e5, 1e6}; ``learning_starts`` in {0, 1000, 5000,
    20000} (those up to a quarter of the trial); gamma as above; ``train_freq`` 1-8 vector
    steps (each ``n_envs`` transitions); ``gradient_steps`` from a replay ratio of
    ``2**replay_ratio_pow`` (1/4 to 2) sampled transitions per new one;
    ``target_update_interval`` log-uniform in [1000, 20000] transitions;
    ``exploration_fraction`` in [0.05, 0.5], ``exploration_final_eps`` in [0.01, 0.2];
    ``net_arch`` and ``activation_fn`` as above.

    Parameters
    ----------
    algo : str
        One of :data:`TUNABLE_ALGOS`.
    n_envs : int
        Training envs (a power of two up to :data:`MAX_N_ENVS`).
    timesteps : int
        Training steps per trial (>= 1024): bounds the PPO rollout and DQN's learning_starts.
    """
    if algo not in TUNABLE_ALGOS:
        raise fail("algo", algo, f"one of {list(TUNABLE_ALGOS)}")
    common: dict[str, BaseDistribution] = {
        "learning_rate": FloatDistribution(1e-5, 3e-3, log=True),
        "one_minus_gamma": FloatDistribution(1e-3, 0.1, log=True),
        "net_arch": CategoricalDistribution(list(NET_ARCHS)),
        "activation_fn": CategoricalDistribution(list(ACTIVATIONS)),
    }
    if algo == "dqn":
        starts = [c for c in (0, 1000, 5000, 20000) if c <= timesteps // 4]
        return {
            **common,
            "batch_size_pow": IntDistribution(5, 8),
            "buffer_size": CategoricalDistribution([50_000, 100_000, 300_000, 1_000_000]),
            "learning_starts": CategoricalDistribution(starts),
            "train_freq": IntDistribution(1, 8),
            "replay_ratio_pow": IntDistribution(-2, 1),
            "target_update_interval": IntDistribution(1000, 20000, log=True),
            "exploration_fraction": FloatDistribution(0.05, 0.5),
            "exploration_final_eps": FloatDistribution(0.01, 0.2),
        }
    top = min(ROLLOUT_POWS[1], int(math.log2(timesteps)))
    return {
        **common,
        "rollout_pow": IntDistribution(ROLLOUT_POWS[0], top),
        "batch_size_pow": IntDistribution(*BATCH_POWS),
        "n_epochs": CategoricalDistribution([3, 5, 10, 20]),
        "one_minus_gae_lambda": FloatDistribution(1e-3, 0.2, log=True),
        "ent_coef": FloatDistribution(1e-7, 0.05, log=True),
        "clip_range": CategoricalDistribution([0.1, 0.2, 0.3, 0.4]),
        "max_grad_norm": FloatDistribution(0.3, 2.0),
    }


def sample(trial: optuna.Trial, space: dict[str, BaseDistribution]) -> dict[str, Any]:
    """Draw every parameter of ``space`` through the trial's public ``suggest_*`` calls."""
    out: dict[str, Any] = {}
    for name, dist in space.items():
        if isinstance(dist, FloatDistribution):
            out[name] = trial.suggest_float(name, dist.low, dist.high, log=dist.log)
        elif isinstance(dist, IntDistribution):
            out[name] = trial.suggest_int(name, dist.low, dist.high, log=dist.log)
        elif isinstance(dist, CategoricalDistribution):
            out[name] = trial.suggest_categorical(name, dist.choices)
        else:  # pragma: no cover - search_space builds only the three kinds above
            raise TypeError(f"unsupported distribution {dist!r}")
    return out


def hyperparameters(
    algo: str, params: dict[str, Any], n_envs: int, base: dict[str, Any] | None = None
) -> dict[str, Any]:
    """A zoo-style hyperparameter entry from a point of :func:`search_space`.

    Parameters
    ----------
    algo : str
        One of :data:`TUNABLE_ALGOS`.
    params : dict
        Optuna's parameters of a trial (``trial.params``).
    n_envs : int
        Training envs of the study.
    base : dict or None
        The hyperparameter file's entry; the sampled keys and ``vec: native``, ``n_envs``
        override it.

    Returns
    -------
    dict
        Plain YAML/JSON values: run settings and the algorithm's arguments, with
        ``policy_kwargs`` ``{net_arch: [...], activation_fn: name}``.
    """
    p = params
    entry: dict[str, Any] = {**(base or {}), "vec": "native", "n_envs": int(n_envs)}
    entry.update(learning_rate=float(p["learning_rate"]), gamma=1.0 - float(p["one_minus_gamma"]))
    if algo == "dqn":
        batch = 2 ** int(p["batch_size_pow"])
        ratio = 2.0 ** int(p["replay_ratio_pow"])
        train_freq = int(p["train_freq"])
        entry.update(
            batch_size=batch,
            buffer_size=int(p["buffer_size"]),
            learning_starts=int(p["learning_starts"]),
            train_freq=train_freq,
            gradient_steps=max(1, round(ratio * train_freq * n_envs / batch)),
            target_update_interval=int(p["target_update_interval"]),
            exploration_fraction=float(p["exploration_fraction"]),
            exploration_final_eps=float(p["exploration_final_eps"]),
        )
    else:
        entry.update(
            n_steps=2 ** int(p["rollout_pow"]) // n_envs,
            batch_size=2 ** int(p["batch_size_pow"]),
            n_epochs=int(p["n_epochs"]),
            gae_lambda=1.0 - float(p["one_minus_gae_lambda"]),
            ent_coef=float(p["ent_coef"]),
            clip_range=float(p["clip_range"]),
            max_grad_norm=float(p["max_grad_norm"]),
        )
    entry["policy_kwargs"] = {
        "net_arch": list(NET_ARCHS[p["net_arch"]]),
        "activation_fn": str(p["activation_fn"]),
    }
    return entry


# ----------------------------------------------------------------------------------------------
# a trial: training with intermediate held-out evaluations
# ----------------------------------------------------------------------------------------------


class HeldOutEvaluation:
    """Mean cost per step (dB) of a model's deterministic policy on fixed held-out episodes.

    The episodes run together in one :class:`~bot_env.envs.vector_env.BOTVectorEnv`
    (bit-identical to ``BOTEnv.reset(seed=s)`` for each seed ``s``), reset with the same seeds
    at every call, so every evaluation of every trial scores the same episodes.

    Parameters
    ----------
    env_id : str
        A registered scenario id.
    env_kwargs : dict
        Scenario overrides (those of training).
    seeds : list of int
        One seed per episode.
    masked : bool
        Pass the env's action masks to ``predict`` (MaskablePPO).
    """

    def __init__(
        self, env_id: str, env_kwargs: dict[str, Any], seeds: list[int], masked: bool
    ) -> None:
        from bot_env.envs.vector_env import BOTVectorEnv

        self.env = BOTVectorEnv(ALL_SCENARIO_IDS[env_id], num_envs=len(seeds), **env_kwargs)
        self.seeds = list(seeds)
        self.masked = masked

    def __call__(self, model: Any) -> float:
        """The mean over episodes of each episode's mean stage cost (dB per step).

        Observations go through the training ``VecNormalize`` statistics (not updated here);
        actions are deterministic.
        """
        vecnorm = model.get_vec_normalize_env()
        obs, _ = self.env.reset(seed=self.seeds)
        n = len(self.seeds)
        total = np.zeros(n)
        steps = np.zeros(n, dtype=np.int64)
        done = np.zeros(n, dtype=bool)
        while not done.all():
            x = vecnorm.normalize_obs(obs) if vecnorm is not None else obs
            if self.masked:
                masks = self.env.action_masks()
                action, _ = model.predict(x, deterministic=True, action_masks=masks)
            else:
                action, _ = model.predict(x, deterministic=True)
            obs, _, terminated, truncated, info = self.env.step(action)
            active = ~done
            total[active] += np.asarray(info["cost"], dtype=float)[active]
            steps[active] += 1
            done |= np.asarray(terminated) | np.asarray(truncated)
        return float(np.mean(total / steps))

    def close(self) -> None:
        """Close the vector env."""
        self.env.close()


def _trial_callback(
    trial: optuna.Trial, evaluate: Callable[[Any], float], eval_every: int, timesteps: int
) -> Any:
    """An SB3 callback: held-out evaluations at ``k * eval_every`` < timesteps, and pruning.

    Each point is reported at its nominal step ``k * eval_every`` (the same for every trial,
    as the pruner compares trials step by step), evaluated at the first training step at or
    after it; the actual steps are kept in ``callback.actual_steps``.
    """
    from stable_baselines3.common.callbacks import BaseCallback

    class TrialCallback(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.next_point = eval_every
            self.pruned = False
            self.actual_steps: dict[int, int] = {}

        def _on_step(self) -> bool:
            if self.next_point >= timesteps or self.num_timesteps < self.next_point:
                return True
            point = self.next_point
            self.next_point += eval_every
            value = evaluate(self.model)
            self.actual_steps[point] = int(self.num_timesteps)
            trial.report(value, point)
            if trial.should_prune():
                self.pruned = True
                return False
            return True

    return TrialCallback()


def objective(trial: optuna.Trial, cfg: StudyConfig, base: dict[str, Any]) -> float:
    """Train one trial and return its final held-out mean cost (dB per step).

    Raises ``optuna.TrialPruned`` when the pruner stops the trial or the training diverges
    (``ValueError``, not a ConfigError, or ``FloatingPointError``; the error is kept in the
    trial's ``error`` attribute).
    """
    import torch

    from agents.rl.hyperparameters import policy_kwargs
    from agents.rl.train import make_model, normalized_training_env, training_env_kwargs

    torch.set_num_threads(1)
    entry = hyperparameters(
        cfg.algo, sample(trial, search_space(cfg.algo, cfg.n_envs, cfg.timesteps)), cfg.n_envs, base
    )
    trial.set_user_attr("hyperparameters", entry)
    settings, params = split_run_settings(cfg.algo, entry)
    kwargs = training_env_kwargs(cfg.env_id, cfg.env_kwargs)
    pk = policy_kwargs(params.pop("policy_kwargs", None))
    evaluate = HeldOutEvaluation(cfg.env_id, kwargs, cfg.eval_seeds, cfg.algo == "maskable_ppo")
    callback = _trial_callback(trial, evaluate, cfg.eval_every, cfg.timesteps)
    venv = None
    try:
        venv = normalized_training_env(cfg.env_id, cfg.seed, settings, kwargs, params["gamma"])
        model = make_model(cfg.algo, venv, cfg.seed, settings, params, pk)
        model.learn(total_timesteps=cfg.timesteps, callback=callback)
        trial.set_user_attr("steps", int(model.num_timesteps))
        if callback.pruned:
            trial.set_user_attr("eval_steps", callback.actual_steps)
            raise optuna.TrialPruned(f"pruned at {max(callback.actual_steps)} steps")
        value = evaluate(model)
    except ConfigError:
        raise
    except (ValueError, FloatingPointError) as err:  # diverged (NaN logits, ...): as rl-zoo3
        trial.set_user_attr("error", f"{type(err).__name__}: {err}")
        raise optuna.TrialPruned(f"training failed: {err}") from err
    finally:
        if venv is not None:
            venv.close()
        evaluate.close()
    trial.set_user_attr("eval_steps", {**callback.actual_steps, cfg.timesteps: model.num_timesteps})
    trial.report(value, cfg.timesteps)
    return value


# ----------------------------------------------------------------------------------------------
# the study: storage, sampler, pruner, workers
# ----------------------------------------------------------------------------------------------


def _storage(cfg: StudyConfig) -> optuna.storages.RDBStorage:
    """The study's SQLite storage, with Optuna's heartbeat (a dead trial becomes FAIL)."""
    cfg.study_dir.mkdir(parents=True, exist_ok=True)
    url = f"sqlite:///{(cfg.study_dir / 'study.db').resolve()}"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return optuna.storages.RDBStorage(
            url,
            engine_kwargs={"connect_args": {"timeout": 60}},
            heartbeat_interval=HEARTBEAT_S,
            grace_period=GRACE_S,
        )


def sampler_seed(seed: int, trials_before: int, worker: int) -> int:
    """The TPE seed of a session, from the study seed, the trials before it and the worker.

    So a resumed session or a second worker draws new points, not the first session's again.
    """
    return int(np.random.SeedSequence([seed, trials_before, worker]).generate_state(1)[0])


def _pruner(cfg: StudyConfig) -> optuna.pruners.BasePruner:
    if cfg.pruner == "none":
        return optuna.pruners.NopPruner()
    return optuna.pruners.MedianPruner(
        n_startup_trials=cfg.pruner_startup_trials,
        n_warmup_steps=int(cfg.pruner_warmup_steps or 0),
        interval_steps=1,
    )


def _open_study(cfg: StudyConfig, seed: int) -> optuna.Study:
    sampler = optuna.samplers.TPESampler(
        seed=seed, n_startup_trials=cfg.sampler_startup_trials, multivariate=True
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return optuna.create_study(
            study_name=cfg.study_name,
            storage=_storage(cfg),
            sampler=sampler,
            pruner=_pruner(cfg),
            direction="minimize",
            load_if_exists=True,
        )


def _finished(study: optuna.Study) -> list[FrozenTrial]:
    return study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.PRUNED))


def best_trial(study: optuna.Study) -> FrozenTrial | None:
    """The complete trial of lowest cost (the first of equals), or None."""
    done = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    return min(done, key=lambda t: (t.value, t.number)) if done else None


def progress_line(study: optuna.Study, trial: FrozenTrial, target: int) -> str:
    """One line per finished trial: number, state and value, best so far, wall time."""
    wall = trial.duration.total_seconds() if trial.duration else float("nan")
    if trial.state == TrialState.COMPLETE:
        what = f"{trial.value:.3f} dB/step"
    elif trial.state == TrialState.PRUNED:
        err = trial.user_attrs.get("error")
        if err or trial.value is None:
            what = f"pruned ({(err or 'no evaluation')[:80]})"
        else:
            last = trial.last_step
            what = f"pruned at {last} steps ({trial.value:.3f} dB/step)"
    else:
        what = trial.state.name.lower()
    best = best_trial(study)
    best_s = f"{best.value:.3f} (trial {best.number})" if best else "none yet"
    return (
        f"trial {trial.number}: {what} | best {best_s} | {wall:.1f} s | "
        f"{len(_finished(study))}/{target} finished"
    )


def _optimize(cfg: StudyConfig, base: dict[str, Any], n_trials: int, seed: int) -> int:
    """Run ``n_trials`` trials in this process (one worker); returns the number run."""
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = _open_study(cfg, seed)

    def after_trial(study: optuna.Study, trial: FrozenTrial) -> None:
        print(progress_line(study, trial, cfg.trials), flush=True)
        write_record(study, cfg)

    study.optimize(
        lambda trial: objective(trial, cfg, base),
        n_trials=n_trials,
        callbacks=[after_trial],
        gc_after_trial=True,
    )
    return n_trials


def _worker(cfg: StudyConfig, base: dict[str, Any], n_trials: int, seed: int) -> int:
    """A worker process's share of the trials (top level, for the process pool)."""
    import bot_env  # noqa: F401  (registers the env ids in the worker)

    return _optimize(cfg, base, n_trials, seed)


def run_study(cfg: StudyConfig, command: str | None = None) -> optuna.Study:
    """Create or resume the study of ``cfg`` and run the trials its budget still lacks.

    Parameters
    ----------
    cfg : StudyConfig
        The settings (validated here).
    command : str or None
        Recorded in ``study.json`` (default: this process's command line).

    Returns
    -------
    optuna.Study
        The study, reloaded after the session (its record files written).

    Raises
    ------
    ConfigError
        A bad setting, or a resumed study whose fixed settings (everything but ``trials`` and
        ``workers``) differ from the stored ones.
    """
    from agents.experiments.parallel import run_jobs

    cfg = cfg.checked()
    base = load_hyperparameters(cfg.algo, cfg.env_id, cfg.config_path)
    split_run_settings(cfg.algo, base)  # a bad run setting in the file fails here, not in a trial
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = _open_study(cfg, cfg.seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        optuna.storages.fail_stale_trials(study)  # trials of a killed session, after GRACE_S
    _check_resume(study, cfg, base)
    before = len([t for t in study.trials if t.state != TrialState.WAITING])
    for other in cfg.enqueue_best_of:
        enqueue_best_of(study, cfg, Path(other))
    missing = max(0, cfg.trials - len(_finished(study)))
    workers = min(cfg.workers, missing) if missing else 1
    shares = [missing // workers + (i < missing % workers) for i in range(workers)]
    seeds = [sampler_seed(cfg.seed, before, i) for i in range(workers)]
    session = {
        "command": command if command is not None else " ".join(sys.argv),
        "started": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "trials_requested": cfg.trials,
        "trials_run": 0,
        "workers": workers,
        "sampler_seeds": seeds,
        "wall_time_s": None,
        "versions": versions(),
    }
    sessions = [*study.user_attrs.get("sessions", []), session]
    study.set_user_attr("sessions", sessions)
    write_record(study, cfg)
    t0 = time.perf_counter()
    try:
        if missing and workers == 1:
            _optimize(cfg, base, missing, seeds[0])
        elif missing:
            jobs = [(cfg, base, n, s) for n, s in zip(shares, seeds, strict=True)]
            run_jobs(_worker, jobs, workers=workers)
    finally:  # also after Ctrl-C: the session's wall time and trials stay on record
        elapsed = time.perf_counter() - t0
        session.update(trials_run=len(study.trials) - before, wall_time_s=elapsed)
        study.set_user_attr("sessions", sessions)
        write_record(study, cfg)
    return study


def enqueue_best_of(study: optuna.Study, cfg: StudyConfig, other: Path) -> FrozenTrial:
    """Enqueue the best trial of the study in folder ``other`` as ``study``'s next trial.

    Its values are checked against ``cfg``'s search space (the same algorithm, n_envs and
    budget give the same space); enqueued once (Optuna's ``skip_if_exists``), with the
    source in the trial's ``enqueued_from`` attribute. Returns the other study's best trial.

    Raises
    ------
    ConfigError
        ``other`` holds no study record, no complete trial, or values outside the space.
    """
    record = other / "study.json"
    if not record.is_file() or not (other / "study.db").is_file():
        raise fail("--enqueue-best-of", str(other), "a study folder (study.json, study.db)")
    name = json.loads(record.read_text())["study_name"]
    url = f"sqlite:///{(other / 'study.db').resolve()}"
    source = optuna.load_study(study_name=name, storage=url)
    best = best_trial(source)
    if best is None:
        raise fail("--enqueue-best-of", str(other), "a study with a complete trial")
    space = search_space(cfg.algo, cfg.n_envs, cfg.timesteps)
    for key, value in best.params.items():
        dist = space.get(key)
        try:  # Optuna's own check that a value lies in a distribution
            inside = dist is not None and dist._contains(dist.to_internal_repr(value))
        except ValueError:  # a categorical value not among the choices
            inside = False
        if not inside:
            raise fail(
                "--enqueue-best-of",
                f"{other} trial {best.number}: {key}={value!r}",
                f"a study of {cfg.algo} with this search space ({sorted(space)})",
            )
    # once: unless a trial of these values finished, runs or waits (Optuna's skip_if_exists
    # would also count a FAIL trial — one killed with its session — and never retry it)
    alive = (TrialState.COMPLETE, TrialState.PRUNED, TrialState.RUNNING, TrialState.WAITING)
    tried = study.get_trials(deepcopy=False, states=alive)  # a waiting trial's: fixed_params
    if not any(t.system_attrs.get("fixed_params", t.params) == best.params for t in tried):
        study.enqueue_trial(
            best.params,
            user_attrs={"enqueued_from": f"{name} trial {best.number} ({best.value:.3f} dB/step)"},
        )
    return best


def _check_resume(study: optuna.Study, cfg: StudyConfig, base: dict[str, Any]) -> None:
    """Store the fixed settings of a new study, or check them against a resumed one's."""
    fixed = {
        **cfg.fixed_settings(),
        "base_hyperparameters": json.loads(json.dumps(base)),
        "search_space": _space_json(cfg),
    }
    stored = study.user_attrs.get("settings")
    if stored is None:
        study.set_user_attr("settings", fixed)
        return
    if stored.get("search_space") != fixed["search_space"] and all(
        stored.get(k) == v for k, v in fixed.items() if k != "search_space"
    ):
        raise ConfigError(
            f"search space: the study in {cfg.study_dir} was run with another search space "
            f"than this code's {cfg.algo} space; allowed: resuming with the same code, or a "
            "new study (another --out or --seed)"
        )
    options = {"env_id": "env", "base_hyperparameters": "config"}
    for key, value in fixed.items():
        if key != "search_space" and stored.get(key) != value:
            option = "--" + options.get(key, key).replace("_", "-")
            raise ConfigError(
                f"{option}: got {value!r}; allowed: {stored.get(key)!r}, the value of the study "
                f"in {cfg.study_dir} (a resumed study keeps its settings; only --trials and "
                "--workers may change; use another --out or --seed for a new study)"
            )


def _space_json(cfg: StudyConfig) -> dict[str, Any]:
    space = search_space(cfg.algo, cfg.n_envs, cfg.timesteps)
    return {k: json.loads(distribution_to_json(d)) for k, d in space.items()}


def versions() -> dict[str, str]:
    """:func:`~agents.rl.algorithms.library_versions` plus Optuna's."""
    return {**library_versions(), "optuna": optuna.__version__}


# ----------------------------------------------------------------------------------------------
# the record: trials.csv, best.yaml, study.json
# ----------------------------------------------------------------------------------------------


def _atomic_write(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file (workers may write at once)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def trial_rows(study: optuna.Study) -> list[dict[str, Any]]:
    """One row per trial for ``trials.csv``."""
    trials = study.get_trials(deepcopy=False)
    points = sorted({s for t in trials for s in t.intermediate_values})
    rows = []
    for t in trials:
        hp = dict(t.user_attrs.get("hyperparameters", {}))
        pk = hp.pop("policy_kwargs", {}) or {}
        sampled = {k: v for k, v in hp.items() if k not in ("vec", "n_envs")}
        row: dict[str, Any] = {
            "number": t.number,
            "state": t.state.name,
            "value": "" if t.value is None else t.value,
            "wall_time_s": "" if t.duration is None else round(t.duration.total_seconds(), 3),
            "steps": t.user_attrs.get("steps", ""),
            "datetime_start": t.datetime_start.isoformat(timespec="seconds")
            if t.datetime_start
            else "",
            **sampled,
            "net_arch": "x".join(str(n) for n in pk.get("net_arch", [])),
            "activation_fn": pk.get("activation_fn", ""),
            "error": t.user_attrs.get("error", ""),
            "enqueued_from": t.user_attrs.get("enqueued_from", ""),
            "params": json.dumps(t.params, sort_keys=True),
        }
        for s in points:
            row[f"cost@{s}"] = t.intermediate_values.get(s, "")
        rows.append(row)
    return rows


def write_record(study: optuna.Study, cfg: StudyConfig) -> None:
    """Write ``trials.csv``, ``best.yaml`` (when a trial is complete) and ``study.json``."""
    folder = cfg.study_dir
    rows = trial_rows(study)
    fields: list[str] = []
    for row in rows:
        fields += [k for k in row if k not in fields]
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=fields or ["number"], lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    _atomic_write(folder / "trials.csv", text.getvalue())
    best = best_trial(study)
    if best is not None:
        _atomic_write(folder / "best.yaml", best_yaml(study, cfg, best))
    _atomic_write(folder / "study.json", json.dumps(study_summary(study, cfg), indent=2) + "\n")


def best_yaml(study: optuna.Study, cfg: StudyConfig, best: FrozenTrial) -> str:
    """The best trial's entry, keyed by the env id, with a comment on where it comes from."""
    n = {s: len(study.get_trials(deepcopy=False, states=(s,))) for s in TrialState}
    seeds = cfg.eval_seeds
    header = (
        f"# Tuned {cfg.algo} hyperparameters for {cfg.env_id}: trial {best.number} of the\n"
        f"# Optuna study {cfg.study_name!r} (study.db next to this file):\n"
        f"# {n[TrialState.COMPLETE]} complete and {n[TrialState.PRUNED]} pruned trials of "
        f"{cfg.timesteps} training steps, seed {cfg.seed}.\n"
        f"# Held-out mean cost of the final policy: {best.value:.3f} dB/step over "
        f"{len(seeds)} episodes\n# (seeds {seeds[0]}-{seeds[-1]}).\n"
        f"# Use: bot train --algo {cfg.algo} --env {cfg.env_id} --config <this file> ...\n"
    )
    entry = dict(best.user_attrs["hyperparameters"])
    run_keys = [k for k in RUN_DEFAULTS if k in entry]
    ordered = {k: entry[k] for k in run_keys}
    ordered.update({k: v for k, v in entry.items() if k not in run_keys and k != "policy_kwargs"})
    if "policy_kwargs" in entry:
        ordered["policy_kwargs"] = entry["policy_kwargs"]
    body = yaml.safe_dump({cfg.env_id: ordered}, sort_keys=False, default_flow_style=None)
    return header + body


def study_summary(study: optuna.Study, cfg: StudyConfig) -> dict[str, Any]:
    """The content of ``study.json`` (budget, sampler, pruner, seeds, sessions, best)."""
    trials = study.get_trials(deepcopy=False)
    counts = {s.name.lower(): sum(t.state == s for t in trials) for s in TrialState}
    sessions = study.user_attrs.get("sessions", [])
    best = best_trial(study)
    points = [k * cfg.eval_every for k in range(1, cfg.timesteps // cfg.eval_every + 1)]
    points = [p for p in points if p < cfg.timesteps] + [cfg.timesteps]
    settings = study.user_attrs.get("settings", {})
    return {
        "study_name": cfg.study_name,
        "storage": "study.db",
        "algo": cfg.algo,
        "env": cfg.env_id,
        "env_kwargs": cfg.env_kwargs,
        "objective": (
            "minimise the held-out mean cost per step (dB) of the final policy (deterministic "
            f"actions) after timesteps_per_trial training steps, over {cfg.eval_episodes} fixed "
            "episodes (the same for every trial and evaluation point)"
        ),
        "budget": {
            "trials": cfg.trials,
            "timesteps_per_trial": cfg.timesteps,
            "n_envs": cfg.n_envs,
            "vec": "native",
            "eval_every": cfg.eval_every,
            "eval_points": points,
            "eval_episodes": cfg.eval_episodes,
        },
        "seeds": {
            "study": cfg.seed,
            "training": [cfg.seed, cfg.seed + cfg.n_envs - 1],
            "evaluation": [cfg.eval_seeds[0], cfg.eval_seeds[-1]],
            "excluded": [COMPARISON_SEEDS[0], COMPARISON_SEEDS[-1]],
            "sampler": "per session and worker: SeedSequence([seed, trials before, worker])",
        },
        "sampler": {
            "name": "TPESampler",
            "n_startup_trials": cfg.sampler_startup_trials,
            "multivariate": True,
        },
        "pruner": (
            {"name": "NopPruner"}
            if cfg.pruner == "none"
            else {
                "name": "MedianPruner",
                "n_startup_trials": cfg.pruner_startup_trials,
                "n_warmup_steps": cfg.pruner_warmup_steps,
                "interval_steps": 1,
            }
        ),
        "search_space": settings.get("search_space", _space_json(cfg)),
        "base_hyperparameters": settings.get("base_hyperparameters"),
        "trials": counts,
        "best": None
        if best is None
        else {
            "number": best.number,
            "value": best.value,
            "hyperparameters": best.user_attrs.get("hyperparameters"),
        },
        "wall_time_s": {
            "trials_sum": sum(t.duration.total_seconds() for t in trials if t.duration),
            "sessions_sum": sum(s.get("wall_time_s") or 0.0 for s in sessions),
        },
        "sessions": sessions,
        "versions": versions(),
        "determinism": (
            "one worker: a function of the settings (seeded TPE, seeded training on one torch "
            "thread, fixed evaluation episodes); a resumed study differs from an uninterrupted "
            "one by the sampler seed of the new session; workers > 1 are not deterministic"
        ),
        "files": {"trials": "trials.csv", "best": "best.yaml"},
    }
