"""The search space of a tuning study (:mod:`agents.experiments.tuning`): Optuna distributions."""

from __future__ import annotations

import json
import math
from typing import Any

import optuna
from optuna.distributions import (
    BaseDistribution,
    CategoricalDistribution,
    FloatDistribution,
    IntDistribution,
    distribution_to_json,
)

from bot_env.validation import fail

#: the algorithms with a search space
TUNABLE_ALGOS = ("maskable_ppo", "ppo", "dqn")
#: network sizes (hidden layers; SB3's PPO gives the policy and the value net one each)
NET_ARCHS: dict[str, list[int]] = {"small": [64, 64], "medium": [256, 256]}
ACTIVATIONS = ("tanh", "relu")
#: PPO rollouts ``n_steps * n_envs`` of 2**10 to 2**13 transitions (never more than a trial's
#: steps), mini-batches of 2**6 to 2**9: a power of two at most 1024 divides every rollout
ROLLOUT_POWS = (10, 13)
BATCH_POWS = (6, 9)
#: the largest ``n_envs``: a rollout of 1024 transitions leaves each env 8 steps
MAX_N_ENVS = 128


def search_space(algo: str, timesteps: int) -> dict[str, BaseDistribution]:
    """The Optuna distributions of ``algo``'s hyperparameters (docs/rl.md lists the ranges).

    Some are the search's own parameters (``rollout_pow``, ``one_minus_gamma``, ...), which
    :func:`hyperparameters` turns into the algorithm's arguments.

    Parameters
    ----------
    algo : str
        One of :data:`TUNABLE_ALGOS`.
    timesteps : int
        Training steps per trial (>= 1024): bounds the PPO rollout and DQN's learning_starts.
    """
    if algo not in TUNABLE_ALGOS:
        raise fail("algo", algo, f"one of {list(TUNABLE_ALGOS)}")
    common: dict[str, BaseDistribution] = {
        "learning_rate": FloatDistribution(1e-5, 3e-3, log=True),
        "one_minus_gamma": FloatDistribution(1e-3, 0.1, log=True),  # episodes of 23-40 decisions
        "net_arch": CategoricalDistribution(list(NET_ARCHS)),
        "activation_fn": CategoricalDistribution(list(ACTIVATIONS)),
    }
    if algo == "dqn":
        return {**common, **_dqn_space(timesteps)}
    return {**common, **_ppo_space(timesteps)}


def _dqn_space(timesteps: int) -> dict[str, BaseDistribution]:
    """DQN's own distributions (:func:`search_space`), after the common ones."""
    starts = [c for c in (0, 1000, 5000, 20000) if c <= timesteps // 4]  # a quarter of the trial
    return {
        "batch_size_pow": IntDistribution(5, 8),
        "buffer_size": CategoricalDistribution([50_000, 100_000, 300_000, 1_000_000]),
        "learning_starts": CategoricalDistribution(starts),
        "train_freq": IntDistribution(1, 8),
        "replay_ratio_pow": IntDistribution(-2, 1),  # sampled transitions per new one: 1/4-2
        "target_update_interval": IntDistribution(1000, 20000, log=True),
        "exploration_fraction": FloatDistribution(0.05, 0.5),
        "exploration_final_eps": FloatDistribution(0.01, 0.2),
    }


def _ppo_space(timesteps: int) -> dict[str, BaseDistribution]:
    """PPO's and MaskablePPO's own distributions (:func:`search_space`), after the common ones."""
    top = min(ROLLOUT_POWS[1], int(math.log2(timesteps)))
    return {
        "rollout_pow": IntDistribution(ROLLOUT_POWS[0], top),
        "batch_size_pow": IntDistribution(*BATCH_POWS),
        "n_epochs": CategoricalDistribution([3, 5, 10, 20]),
        "one_minus_gae_lambda": FloatDistribution(1e-3, 0.2, log=True),
        "ent_coef": FloatDistribution(1e-7, 0.05, log=True),  # entropy of 5 / 45 moves <= 1.6 / 3.8
        "clip_range": CategoricalDistribution([0.1, 0.2, 0.3, 0.4]),
        "max_grad_norm": FloatDistribution(0.3, 2.0),
    }


def space_json(algo: str, timesteps: int) -> dict[str, Any]:
    """:func:`search_space` as plain JSON (Optuna's ``distribution_to_json`` of each)."""
    space = search_space(algo, timesteps)
    return {k: json.loads(distribution_to_json(d)) for k, d in space.items()}


def in_distribution(dist: BaseDistribution, value: Any) -> bool:
    """Whether ``value`` lies in ``dist``, by ``optuna.trial.create_trial``'s public check."""
    try:
        optuna.trial.create_trial(params={"x": value}, distributions={"x": dist}, value=0.0)
    except ValueError:
        return False
    return True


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
        The hyperparameter file's entry, which the sampled keys, ``vec`` and ``n_envs`` override.

    Returns
    -------
    dict
        Plain YAML/JSON values, with ``policy_kwargs`` ``{net_arch: [...], activation_fn: name}``.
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
