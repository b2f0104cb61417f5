"""Loading a trained stable-baselines3 model and checking that it fits an env.

What :func:`load_model` checks is in docs/rl.md ("Loading a model"); each failure is one line
naming the file, and a model without a run record loads with an :class:`UncheckedModelWarning`.
A model a ``manifest.json`` lists must first have the SHA-256 its record holds, and so must its
statistics (:func:`~agents.rl.model_files.check_model_files`, before anything is unpickled).
A model and its statistics are loaded once per process and file version.

**Loading a model runs code** (its files are pickles): load only models you trust.
"""

from __future__ import annotations

import functools
import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from agents.rl.algorithms import algo_class, check_algo
from agents.rl.model_files import check_model_files
from agents.rl.run_records import RunRecord, model_run_record
from bot_env.sim.features import OBSERVATION_FEATURES, feature_bounds
from bot_env.sim.observation import observation_space
from bot_env.validation import ConfigError, fail


class UncheckedModelWarning(UserWarning):
    """A model without a run record: the scenario and seeds it was trained on are unknown."""


class StaleStatisticsWarning(UserWarning):
    """A best model loaded with its run's final statistics (it has none of its own)."""


_CHECKPOINT = re.compile(r"(.+)_(\d+)_steps")


def stats_paths(model_path: Path) -> tuple[Path, ...]:
    """Where a model's own VecNormalize statistics may be, in order.

    ``<stem>.vecnormalize.pkl`` beside it; for a checkpoint ``<prefix>_<N>_steps.zip``, SB3's
    ``<prefix>_vecnormalize_<N>_steps.pkl``; for a final model, a ``bot train`` run's
    ``vecnormalize.pkl`` and rl-zoo3's ``<stem>/vecnormalize.pkl`` (beside ``<env>.zip``).
    """
    path = Path(model_path)
    folder, stem = path.parent, path.stem
    out = [folder / f"{stem}.vecnormalize.pkl"]
    checkpoint = _CHECKPOINT.fullmatch(stem)
    if checkpoint:
        out.append(folder / f"{checkpoint[1]}_vecnormalize_{checkpoint[2]}_steps.pkl")
    elif stem != "best_model":
        out += [folder / "vecnormalize.pkl", folder / stem / "vecnormalize.pkl"]
    return tuple(out)


def _final_stats(model_path: Path) -> Path | None:
    """The final statistics of the run of a ``best_model.zip`` that has none of its own.

    A ``bot train`` run's ``vecnormalize.pkl``, or rl-zoo3's ``<env>/vecnormalize.pkl``.
    """
    from agents.rl.zoo import zoo_run_files

    folder = model_path.parent
    if (folder / "vecnormalize.pkl").is_file():
        return folder / "vecnormalize.pkl"
    files = zoo_run_files(model_path)
    if files is not None and (files[0].parent / "vecnormalize.pkl").is_file():
        return files[0].parent / "vecnormalize.pkl"
    return None


def statistics_file(model_path: str | Path) -> Path | None:
    """The VecNormalize statistics to load with a model, or None if there are none.

    Its own (:func:`stats_paths`); for a ``best_model.zip`` without its own, its run's final
    statistics with a :class:`StaleStatisticsWarning`.
    """
    path = Path(model_path)
    own = next((q for q in stats_paths(path) if q.is_file()), None)
    if own is not None or path.stem != "best_model":
        return own
    final = _final_stats(path)
    if final is not None:
        warnings.warn(
            f"model: {path} has no {path.stem}.vecnormalize.pkl of its own: normalizing with "
            f"its run's final statistics {final}, not those it was selected with",
            StaleStatisticsWarning,
            stacklevel=3,
        )
    return final


class _SpacesOnly(gym.Env):
    """An env with only spaces: what ``VecNormalize.load`` needs to check and attach to."""

    def __init__(self, observation_space: gym.Space, action_space: gym.Space) -> None:
        self.observation_space = observation_space
        self.action_space = action_space


def _stamp(path: Path) -> tuple[int, int]:
    """A file's version for the load caches: mtime (ns) and size."""
    st = path.stat()
    return st.st_mtime_ns, st.st_size


def _one_line(err: BaseException) -> str:
    return f"{type(err).__name__}: {' '.join(str(err).split())}"


@functools.lru_cache(maxsize=64)
def _load_model(algo: str, path_str: str, stamp: tuple[int, int]) -> Any:
    """The SB3 model at ``path_str``, loaded once per process and file version (``stamp``)."""
    import torch

    torch.set_num_threads(1)
    try:
        return algo_class(algo).load(path_str, device="cpu")
    except Exception as err:  # zip/pickle/torch errors all mean "not a model"
        raise ConfigError(
            f"model: {path_str} could not be loaded as a {algo} model ({_one_line(err)}); "
            f"allowed: a model.zip saved by `bot train --algo {algo}`"
        ) from None


@functools.lru_cache(maxsize=64)
def _load_normalizer(
    algo: str, path_str: str, stamp: tuple[int, int], stats_str: str, stats_stamp: tuple[int, int]
) -> Any:
    """The VecNormalize statistics ``stats_str`` of the model ``path_str`` (not training)."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    model = _load_model(algo, path_str, stamp)
    allowed = (
        "the vecnormalize.pkl saved with this model, or --no-normalize on `bot eval` "
        "(agent option 'normalize': false) to evaluate it on raw observations"
    )
    venv = DummyVecEnv([lambda: _SpacesOnly(model.observation_space, model.action_space)])
    try:
        normalizer = VecNormalize.load(stats_str, venv)
    except Exception as err:  # pickle errors, another object, statistics of another shape
        raise ConfigError(
            f"model: its VecNormalize statistics {stats_str} could not be loaded "
            f"({_one_line(err)}); allowed: {allowed}"
        ) from None
    mean: Any = getattr(getattr(normalizer, "obs_rms", None), "mean", None)
    shape = model.observation_space.shape
    if not isinstance(normalizer, VecNormalize) or np.shape(mean) != tuple(shape):
        raise ConfigError(
            f"model: its VecNormalize statistics {stats_str} do not fit the model (observation "
            f"shape {shape}); allowed: {allowed}"
        )
    normalizer.training = False
    return normalizer


def _describe(space: gym.Space, other: gym.Space) -> str:
    """A short name of ``space`` (Box shape and dtype; bounds only when they tell it apart)."""
    if isinstance(space, gym.spaces.Box):
        text = f"Box{space.shape} {space.dtype}"
        box = isinstance(other, gym.spaces.Box)
        if box and space.shape == other.shape and space.dtype == other.dtype:
            text += f" with bounds [{np.min(space.low):g}, {np.max(space.high):g}] (other bounds)"
        return text
    return str(space)


def scenario_spaces(env_id: str) -> tuple[gym.spaces.Box, gym.spaces.Discrete, str]:
    """The observation and action spaces and the scenario name of a registered env id.

    From its scenario file alone (no TL field is built).
    """
    from bot_env.registration import ALL_SCENARIO_IDS, check_env_id
    from bot_env.scenario import load_scenario

    scenario = load_scenario(ALL_SCENARIO_IDS[check_env_id(env_id)])
    return (
        observation_space(scenario.n_targets),
        gym.spaces.Discrete(scenario.carrier.lattice.n_actions),
        scenario.name,
    )


def with_features(
    obs_space: gym.Space, observation_features: str | None, action_space: gym.Space
) -> gym.Space:
    """``obs_space`` with the bounds of ``observation_features`` appended (float32 Box).

    ``obs_space`` itself for None or a space that is not a Box.
    """
    if observation_features is None or not isinstance(obs_space, gym.spaces.Box):
        return obs_space
    n_actions = int(getattr(action_space, "n", 0))
    f_low, f_high = feature_bounds(observation_features, n_actions)
    low = np.concatenate([obs_space.low, f_low]).astype(np.float32)
    high = np.concatenate([obs_space.high, f_high]).astype(np.float32)
    return gym.spaces.Box(low, high, dtype=np.float32)


def _agent_features(
    model_space: gym.Space,
    obs_space: gym.Space,
    action_space: gym.Space,
    record: RunRecord | None,
    env_features: str | None,
) -> tuple[str | None, str | None, gym.Space]:
    """What the model's observation must be, against the env's.

    Returns ``(appended, expected, space)``: the features the agent must append itself, those
    the model is checked against beyond the env's, and the space it must have: with a run
    record, its features unless the env gives them; without, whichever of the env's space
    with any features appended the model has.
    """
    if record is not None:
        theirs = record.observation_features
        if theirs is None or theirs == env_features:
            return None, None, obs_space
        return theirs, theirs, with_features(obs_space, theirs, action_space)
    if env_features is None and model_space != obs_space:
        for features in OBSERVATION_FEATURES:
            space = with_features(obs_space, features, action_space)
            if model_space == space:
                return features, None, space
    return None, None, obs_space


@dataclass(frozen=True)
class LoadedModel:
    """A checked SB3 model, its VecNormalize statistics (None: raw observations), its run record.

    ``features``: the observation features the agent computes itself and appends to the env's
    observation; None: the env's observation is the model's.
    """

    model: Any
    normalizer: Any
    record: RunRecord | None
    features: str | None = None


def load_model(
    algo: str,
    path: str | Path,
    obs_space: gym.Space,
    action_space: gym.Space,
    scenario: str,
    env_label: str,
    normalize: bool = True,
    env_features: str | None = None,
) -> LoadedModel:
    """Load a model for an env and check it fits (see the module docstring).

    Parameters
    ----------
    algo : str
        The algorithm (``ppo``, ``dqn``, ...).
    path : str or Path
        The model file.
    obs_space, action_space : gym.Space
        The env's spaces.
    scenario : str
        The env's scenario name (``scenario3``), compared with the run record's env.
    env_label : str
        How messages name the env (its id).
    normalize : bool
        Normalize observations with the model's statistics (required to exist unless its run
        was recorded as trained without them); False: raw observations.
    env_features : str or None
        The env's ``observation_features`` (None: the default observation). A model trained
        on other features is checked against the env's space with them appended
        (:attr:`LoadedModel.features`).

    Raises
    ------
    ConfigError
        One line naming the file, for a missing, unreadable or mismatched model, run record or
        statistics file, and for a model or statistics file whose SHA-256 is not its manifest
        record's.
    """
    algo = check_algo(algo)
    path = Path(path)
    if not path.is_file():
        raise fail("model", str(path), "an existing model.zip from `bot train`")
    record = _checked_record(path, algo, scenario, env_label)
    stats = statistics_file(path) if normalize else None
    check_model_files(path, stats)  # before anything is unpickled
    resolved = str(path.resolve())
    stamp = _stamp(path)
    model = _load_model(algo, resolved, stamp)
    features, expected, space = _agent_features(
        model.observation_space, obs_space, action_space, record, env_features
    )
    _check_spaces(path, env_label, model, space, action_space, expected)
    normalizer = None
    if normalize:
        normalizer = _normalizer(algo, path, resolved, stamp, stats, record)
    return LoadedModel(model, normalizer, record, features)


def _checked_record(path: Path, algo: str, scenario: str, env_label: str) -> RunRecord | None:
    """The model's run record, which must name ``algo`` and the env's scenario (or a warning)."""
    from bot_env.registration import ALL_SCENARIO_IDS

    record = model_run_record(path)
    if record is None:
        warnings.warn(
            f"model: {path} has no run record (no run.json beside it, no record in a "
            "models/manifest.json): the scenario and the seeds it was trained on are not checked",
            UncheckedModelWarning,
            stacklevel=4,
        )
    else:
        if record.algo != algo:
            raise ConfigError(
                f"model: {path} was trained with {record.algo} (run record {record.source}), "
                f"not {algo}; allowed: {record.algo}:{path}"
            )
        if ALL_SCENARIO_IDS.get(record.env, record.env) != scenario:
            raise ConfigError(
                f"model: {path} was trained on {record.env} (run record {record.source}), "
                f"not on {env_label}; allowed: a model trained on {env_label}"
            )
    return record


def _check_spaces(
    path: Path,
    env_label: str,
    model: Any,
    space: gym.Space,
    action_space: gym.Space,
    expected: str | None,
) -> None:
    """The model's observation space must be ``space``, its action space the env's."""
    for kind, theirs, ours in (
        ("observation", model.observation_space, space),
        ("action", model.action_space, action_space),
    ):
        if theirs != ours:
            env_text = "the env's"
            if kind == "observation" and expected is not None:
                env_text += f" with the {expected} features of its run record appended"
            raise ConfigError(
                f"model: {path} does not fit {env_label}: its {kind} space is "
                f"{_describe(theirs, ours)}, {env_text} {_describe(ours, theirs)}; allowed: a "
                f"model trained on {env_label}"
            )


def _normalizer(
    algo: str,
    path: Path,
    resolved: str,
    stamp: tuple[int, int],
    stats: Path | None,
    record: RunRecord | None,
) -> Any:
    """The model's VecNormalize statistics ``stats``; None if its run was trained without them."""
    if stats is not None:
        return _load_normalizer(algo, resolved, stamp, str(stats), _stamp(stats))
    if record is None or record.normalize is not False:
        names = " or ".join(str(q.relative_to(path.parent)) for q in stats_paths(path))
        raise ConfigError(
            f"model: {path} has no VecNormalize statistics beside it ({names}); allowed: "
            "the model with the vecnormalize.pkl it was trained with, or --no-normalize on "
            "`bot eval` (agent option 'normalize': false) to evaluate it on raw observations"
        )
    return None


def check_model(
    algo: str, path: str | Path, env_id: str, normalize: bool = True
) -> RunRecord | None:
    """:func:`load_model` against a registered env id (no env built); the model's run record."""
    obs_space, action_space, scenario = scenario_spaces(env_id)
    return load_model(algo, path, obs_space, action_space, scenario, env_id, normalize).record
