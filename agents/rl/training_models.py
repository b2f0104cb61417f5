"""The model of a training run: a new one, a saved one continued (``-i``), the steps it trains."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from agents.rl.algorithms import algo_class
from agents.rl.hyperparameters import RunSettings, algorithm_arguments
from bot_env.validation import ConfigError, fail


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
    """The SB3 / sb3-contrib model of a run on ``venv`` (``params`` as the file holds them)."""
    return algo_class(algo)(
        settings.policy,
        venv,
        seed=seed,
        verbose=verbose,
        policy_kwargs=pk,
        tensorboard_log=tensorboard_log,
        **algorithm_arguments(params),
    )


def continued_model(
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
    venv = _with_statistics(path, raw_venv, settings)
    model = _load_onto(algo, path, venv, params, tensorboard_log, verbose)
    if hasattr(model, "learning_starts"):  # off-policy: SB3 saves no replay buffer in the zip
        # warm the empty buffer up again, as a new run does (rl-zoo3 saves the buffer instead)
        model.learning_starts = int(model.num_timesteps) + int(model.learning_starts)
    model.set_random_seed(seed)
    return model, venv


def _with_statistics(path: Path, raw_venv: Any, settings: RunSettings) -> Any:
    """``raw_venv`` in the saved model's VecNormalize statistics (training), if the run has them."""
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.rl.model_files import check_model_files
    from agents.rl.model_loading import statistics_file

    stats = statistics_file(path)
    check_model_files(path, stats)  # the model and its statistics, before either is unpickled
    if stats is not None and not settings.normalize:
        allowed = f"true: {path} was trained on normalized observations ({stats.name})"
        raise fail("normalize", False, allowed)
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
    return venv


def _load_onto(
    algo: str,
    path: Path,
    venv: Any,
    params: dict[str, Any],
    tensorboard_log: str | None,
    verbose: int,
) -> Any:
    """The saved model ``path`` loaded onto ``venv``, with the run's algorithm arguments."""
    kwargs = algorithm_arguments(params)
    try:
        return algo_class(algo).load(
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


def training_steps(model: Any, requested: int) -> int:
    """The steps a ``learn(requested)`` call trains: whole rollouts, counted from now.

    SB3 stops at the end of the rollout that reaches ``requested`` (``n_steps * n_envs``
    steps; DQN: ``train_freq * n_envs``; a ``train_freq`` in episodes is left as asked).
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
