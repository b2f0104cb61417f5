"""A trained stable-baselines3 model as an agent (``--agent ALGO:PATH``).

The model decides from the observation it is given, normalized with its run's saved
``VecNormalize`` statistics through SB3's own API (``VecNormalize.load`` and
``normalize_obs``); MaskablePPO also gets the step's feasible moves.

Before a model acts it is checked (:func:`load_model`), each failure one line naming the file:

* its run record (``run.json`` beside a ``bot train`` model, or its record in
  the ``manifest.json`` of its models folder, :func:`model_run_record`) must name
  the same algorithm and the env's scenario; a model without one is loaded with an
  :class:`UncheckedModelWarning` (its scenario and seeds cannot be checked);
* its observation and action spaces must be the env's - or, for a model trained on the
  planner's observation features (``env_kwargs: {observation_features: planner}`` in its run
  record, the ``maskable_ppo_planner`` models of ``scripts/train_baselines.py``), the env's
  with those features appended: the agent then computes them itself from the mission and the
  step's decision view (:meth:`RLAgent.model_observation`, equal bit for bit to the env's
  ``observation_features="planner"``), so such a model acts in the default envs of
  ``bot eval --agent maskable_ppo:PATH`` and ``bot compare`` like any other;
* its VecNormalize statistics must be beside it (:func:`statistics_file`: its own,
  ``<stem>.vecnormalize.pkl`` - ``models/<algo>/<env>/<seed>.vecnormalize.pkl``, a run's
  ``best_model.vecnormalize.pkl``, a checkpoint's ``rl_model_vecnormalize_<N>_steps.pkl`` -
  or a run's ``vecnormalize.pkl``, rl-zoo3's ``<env>/vecnormalize.pkl``), unless its run was
  trained without them or the user asks for raw observations (``bot eval --no-normalize``,
  the agent option ``{"name": ALGO, "path": PATH, "normalize": false}``); an unreadable
  model or statistics file is a ConfigError.

Run folders of ``bot train`` (``runs/<algo>/<env>/<seed>[_<k>]/``, any earlier layout too),
``models/`` with its manifest, and rl-zoo3's logs (``<algo>/<env>_<k>/<env>.zip``,
``best_model.zip``, with ``<env>/vecnormalize.pkl`` and ``<env>/args.yml``) all load.

**Loading a model runs code.** The ``.zip`` of an SB3 model and its ``vecnormalize.pkl`` are
pickles, and unpickling a file can execute anything its author put in it: load only models
you trust (yours, or the committed ones). ``bot compare`` loads the models of
``models/manifest.json``, and only from inside that folder.
"""

from __future__ import annotations

import functools
import json
import re
import warnings
from dataclasses import dataclass
from pathlib import Path, PurePath
from typing import Any

import gymnasium as gym
import numpy as np
import yaml
from typing_extensions import override

from agents.base import Agent, Info
from agents.rl.algorithms import RL_VARIANTS, algo_class, check_algo
from agents.rl.hyperparameters import run_settings
from bot_env.envs.decision_view import OBSERVATION_KEY
from bot_env.mission import Mission
from bot_env.sim.features import (
    OBSERVATION_FEATURES,
    PlannerFeatures,
    feature_bounds,
    make_features,
)
from bot_env.sim.observation import observation_space
from bot_env.validation import ConfigError, as_float, as_int, fail

#: the keys every ``models/manifest.json`` record has (``scripts/train_baselines.py``)
MANIFEST_KEYS = ("algo", "env", "seed", "model", "timesteps", "wall_time_s")


class UncheckedModelWarning(UserWarning):
    """A model without a run record: the scenario and seeds it was trained on are unknown."""


class StaleStatisticsWarning(UserWarning):
    """A best model loaded with its run's final statistics (it has none of its own)."""


_CHECKPOINT = re.compile(r"(.+)_(\d+)_steps")


def stats_paths(model_path: Path) -> tuple[Path, ...]:
    """Where a model's own VecNormalize statistics may be, in order.

    ``<stem>.vecnormalize.pkl`` beside it (``models/<algo>/<env>/<seed>.vecnormalize.pkl``, a
    run's ``best_model.vecnormalize.pkl``); for a checkpoint ``<prefix>_<N>_steps.zip``,
    SB3's ``<prefix>_vecnormalize_<N>_steps.pkl``; for a final model, a ``bot train`` run's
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

    ``vecnormalize.pkl`` of a ``bot train`` run from before best models kept their own, or
    rl-zoo3's ``<env>/vecnormalize.pkl`` (rl-zoo3 saves the best model's statistics there,
    then overwrites them with the final ones).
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
    statistics with a :class:`StaleStatisticsWarning` (runs of ``bot train`` before
    ``best_model.vecnormalize.pkl``, and rl-zoo3's runs).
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


# ---------------------------------------------------------------- run records
@dataclass(frozen=True)
class RunRecord:
    """What a model's run record says about its training.

    Attributes
    ----------
    algo : str
        The algorithm it was trained with.
    env : str
        The env id it was trained on.
    seed : int
        Its training seed: its training envs reset with ``seed .. seed + n_envs - 1`` and its
        evaluation env with ``EVAL_SEED_OFFSET + seed``.
    n_envs : int
        Its number of training envs.
    normalize : bool or None
        Whether it was trained on VecNormalize-d observations (None: not recorded).
    source : Path
        The file the record comes from (``run.json`` or ``manifest.json``).
    observation_features : str or None
        The observation it was trained on: ``env_kwargs["observation_features"]`` of its run
        (``"planner"``: the planner features appended, :mod:`bot_env.sim.features`), else
        that of its record's variant ``name`` (:data:`~agents.rl.algorithms.RL_VARIANTS`);
        None: the default observation.
    """

    algo: str
    env: str
    seed: int
    n_envs: int
    normalize: bool | None
    source: Path
    observation_features: str | None = None


def record_features(env_kwargs: Any, name: Any, field: str) -> str | None:
    """The observation features a run record names, checked (None: the default observation).

    ``env_kwargs["observation_features"]`` when the record has it, else that of the variant
    ``name`` (a manifest record's ``name``, :data:`~agents.rl.algorithms.RL_VARIANTS`), else
    None. Raises ConfigError naming ``field`` for an ``env_kwargs`` that is not a mapping or
    an unknown value.
    """
    if env_kwargs is None:
        env_kwargs = {}
    if not isinstance(env_kwargs, dict):
        raise fail(f"{field}.env_kwargs", env_kwargs, "a mapping of env overrides")
    if "observation_features" in env_kwargs:
        value = env_kwargs["observation_features"]
    elif isinstance(name, str) and name in RL_VARIANTS:
        value = RL_VARIANTS[name]["env_kwargs"].get("observation_features")
    else:
        value = None
    if value is not None and value not in OBSERVATION_FEATURES:
        allowed = "None or " + " or ".join(repr(v) for v in OBSERVATION_FEATURES)
        raise fail(f"{field}.env_kwargs.observation_features", value, allowed)
    return None if value is None else str(value)


def model_inside(models: Path, model: str, field: str) -> Path:
    """The file a manifest record's ``model`` names, which must lie inside ``models``.

    Raises
    ------
    ConfigError
        For an absolute path, a ``..`` part, or a path that resolves (through links) outside.
    """
    allowed = (
        f"a path inside {models} (relative, without '..'): loading a model runs the pickles "
        "in its files, so a manifest may only name files of its own folder"
    )
    pure = PurePath(model)
    if pure.is_absolute() or ".." in pure.parts or not pure.parts:
        raise fail(field, model, allowed)
    root = Path(models).resolve()
    path = (root / pure).resolve()
    if not path.is_relative_to(root):
        raise fail(field, model, f"{allowed} (it resolves to {path})")
    return path


def _strict_int(value: Any, field: str, ge: int) -> int:
    """An int as JSON stores it (not ``"0"``, ``0.0`` or ``true``), ``>= ge``."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise fail(field, value, f"an integer >= {ge}")
    return as_int(value, field, ge=ge)


def _check_record(rec: Any, i: int, path: Path) -> dict[str, Any]:
    """A manifest record with its required keys, of the right types, its model inside."""
    field = f"rl.models: {path}, record {i}"
    if not isinstance(rec, dict):
        raise fail(field, rec, f"a mapping with keys {list(MANIFEST_KEYS)}")
    missing = [k for k in MANIFEST_KEYS if k not in rec]
    if missing:
        raise ConfigError(
            f"{field} has no {', '.join(map(repr, missing))}; required keys: "
            f"{list(MANIFEST_KEYS)} (scripts/train_baselines.py writes them)"
        )
    for key in ("algo", "env", "model"):
        if not isinstance(rec[key], str) or not rec[key]:
            raise fail(f"{field}.{key}", rec[key], "a non-empty string")
    _strict_int(rec["seed"], f"{field}.seed", 0)
    _strict_int(rec["timesteps"], f"{field}.timesteps", 1)
    as_float(rec["wall_time_s"], f"{field}.wall_time_s", ge=0)
    if "n_envs" in rec:
        _strict_int(rec["n_envs"], f"{field}.n_envs", 1)
    if "name" in rec and (not isinstance(rec["name"], str) or not rec["name"]):
        raise fail(f"{field}.name", rec["name"], "a non-empty string (an algorithm variant)")
    record_features(rec.get("env_kwargs"), rec.get("name"), field)
    model_inside(path.parent, rec["model"], f"{field}.model")
    return rec


def read_manifest_records(path: Path) -> list[dict]:
    """The records of the manifest file ``path``, each checked.

    Each must have the keys of :data:`MANIFEST_KEYS` with their types, and its ``model`` must
    lie inside the manifest's folder (:func:`model_inside`). Raises ConfigError naming the
    file and the record.
    """
    try:
        records = json.loads(Path(path).read_text())
    except json.JSONDecodeError as err:
        raise ConfigError(f"rl.models: {path} is not valid JSON ({err})") from None
    except OSError as err:
        raise ConfigError(f"rl.models: {path} could not be read ({err})") from None
    if not isinstance(records, list):
        raise fail("rl.models manifest", type(records).__name__, "a JSON list of records")
    return [_check_record(rec, i, Path(path)) for i, rec in enumerate(records)]


def record_n_envs(rec: dict[str, Any]) -> int:
    """A manifest record's number of training envs: its own, else its hyperparameter file's."""
    if "n_envs" in rec:
        return int(rec["n_envs"])
    return run_settings(rec["algo"], rec["env"]).n_envs


def _read_run_files(run_json: Path) -> tuple[Any, Any]:
    """``run.json`` and the ``config.yaml`` beside it (``{}`` if absent), parsed."""
    try:
        info = json.loads(run_json.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise ConfigError(
            f"model: its run record {run_json} could not be read ({err}); allowed: the "
            "run.json `bot train` wrote"
        ) from None
    config_path = run_json.with_name("config.yaml")
    config: Any = {}
    if config_path.exists():
        try:
            config = yaml.safe_load(config_path.read_text()) or {}
        except (OSError, yaml.YAMLError) as err:
            msg = " ".join(str(err).split())
            raise ConfigError(f"model: {config_path} could not be read ({msg})") from None
    return info, config


def _mapping_or_none(value: Any) -> dict[str, Any] | None:
    """``value`` if it is a mapping (the ``env_kwargs`` of a hyperparameter entry), else None."""
    return value if isinstance(value, dict) else None


def _bot_train_record(run_json: Path) -> RunRecord:
    """The record of a ``bot train`` run folder: ``run.json`` and the run's ``config.yaml``.

    ``n_envs`` and ``normalize`` from ``run.json``, else from ``config.yaml`` (an rl-zoo3
    entry keyed by the env id, or the top-level keys of runs before that format), else the
    hyperparameter file's.
    """
    info, config = _read_run_files(run_json)
    if not isinstance(info, dict) or not all(k in info for k in ("algo", "env", "seed")):
        raise fail(f"model: run record {run_json}", info, "a mapping with algo, env and seed")
    if not isinstance(config, dict):
        raise fail(f"model: {run_json.with_name('config.yaml')}", config, "a mapping")
    nested = config.get(info["env"])
    entry: dict[str, Any] = nested if isinstance(nested, dict) else config
    seed = _strict_int(info["seed"], f"model: {run_json}: seed", 0)
    if "n_envs" in info:
        n_envs = _strict_int(info["n_envs"], f"model: {run_json}: n_envs", 1)
    elif "n_envs" in entry:
        n_envs = _strict_int(entry["n_envs"], f"model: {run_json.parent}/config.yaml: n_envs", 1)
    else:
        n_envs = run_settings(str(info["algo"]), str(info["env"])).n_envs
    normalize = info.get("normalize", entry.get("normalize"))
    if isinstance(normalize, (str, dict)):  # VecNormalize options (rl-zoo3's form)
        normalize = True
    return RunRecord(
        algo=str(info["algo"]),
        env=str(info["env"]),
        seed=seed,
        n_envs=n_envs,
        normalize=normalize if isinstance(normalize, bool) else None,
        source=run_json,
        observation_features=record_features(
            info.get("env_kwargs", _mapping_or_none(entry.get("env_kwargs"))),
            None,
            f"model: {run_json}",
        ),
    )


def _zoo_record(args_yml: Path, config_yml: Path) -> RunRecord:
    """The record of an rl-zoo3 run: ``<env>/args.yml`` (algo, env, seed) and ``config.yml``.

    rl-zoo3 trains ``n_envs`` envs (1 where its entry is silent) seeded ``seed ..`` and
    evaluates on envs seeded ``seed`` too; ``ppo_lstm`` is our ``recurrent_ppo``.
    """
    from agents.rl.zoo import ZOO_ALGOS, load_zoo_yaml

    args = load_zoo_yaml(args_yml)
    if not isinstance(args, dict) or not all(k in args for k in ("algo", "env", "seed")):
        raise fail(f"model: rl-zoo3 run record {args_yml}", args, "rl-zoo3's args.yml")
    config = load_zoo_yaml(config_yml) if config_yml.is_file() else {}
    config = config if isinstance(config, dict) else {}
    ours = {zoo: algo for algo, zoo in ZOO_ALGOS.items()}
    normalize = config.get("normalize", False)
    return RunRecord(
        algo=ours.get(str(args["algo"]), str(args["algo"])),
        env=str(args["env"]),
        seed=_strict_int(args["seed"], f"model: {args_yml}: seed", 0),
        n_envs=_strict_int(config.get("n_envs", 1), f"model: {config_yml}: n_envs", 1),
        normalize=True if isinstance(normalize, (str, dict)) else bool(normalize),
        source=args_yml,
        observation_features=record_features(
            _mapping_or_none(config.get("env_kwargs", args.get("env_kwargs"))),
            None,
            f"model: {config_yml}",
        ),
    )


def model_run_record(model_path: str | Path) -> RunRecord | None:
    """What a model file was trained on, from its run record; None if it has none.

    ``run.json`` beside it (a ``bot train`` run folder, with the run's ``config.yaml`` for
    ``n_envs`` and ``normalize``), else rl-zoo3's ``<env>/args.yml`` and ``config.yml``
    (:func:`agents.rl.zoo.zoo_run_files`), else its record in the ``manifest.json`` of the models
    folder of ``<models>/<algo>/<env>/<seed>.zip`` (``n_envs`` from the record, else the
    hyperparameter file). Raises ConfigError for an unreadable record.
    """
    from agents.rl.zoo import zoo_run_files

    path = Path(model_path).resolve()
    run_json = path.parent / "run.json"
    if run_json.exists():
        return _bot_train_record(run_json)
    zoo = zoo_run_files(path)
    if zoo is not None:
        return _zoo_record(*zoo)
    if len(path.parents) < 3 or not (path.parents[2] / "manifest.json").exists():
        return None
    manifest = path.parents[2] / "manifest.json"
    for rec in read_manifest_records(manifest):
        if (manifest.parent / rec["model"]).resolve() == path:
            normalize = rec.get("normalize")
            return RunRecord(
                algo=rec["algo"],
                env=rec["env"],
                seed=int(rec["seed"]),
                n_envs=record_n_envs(rec),
                normalize=normalize if isinstance(normalize, bool) else None,
                source=manifest,
                observation_features=record_features(
                    rec.get("env_kwargs"), rec.get("name"), f"model: {manifest}"
                ),
            )
    return None


# ---------------------------------------------------------------- loading


def _stamp(path: Path) -> tuple[int, int]:
    """A file's version for the load caches: mtime (ns) and size."""
    st = path.stat()
    return st.st_mtime_ns, st.st_size


def _one_line(err: BaseException) -> str:
    return f"{type(err).__name__}: {' '.join(str(err).split())}"


@functools.lru_cache(maxsize=64)
def _load_model(algo: str, path_str: str, stamp: tuple[int, int]) -> Any:
    """The SB3 model at ``path_str``, loaded once per process and file version (``stamp``).

    A deterministic policy holds no per-episode state, so every :class:`RLAgent` on the same
    file can share it.
    """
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
    if not isinstance(normalizer, VecNormalize) or np.shape(mean) != tuple(
        model.observation_space.shape
    ):
        raise ConfigError(
            f"model: its VecNormalize statistics {stats_str} do not fit the model (observation "
            f"shape {model.observation_space.shape}); allowed: {allowed}"
        )
    normalizer.training = False
    return normalizer


def _describe(space: gym.Space, other: gym.Space) -> str:
    """A short name of ``space`` (Box shape and dtype; bounds only when they tell it apart)."""
    if isinstance(space, gym.spaces.Box):
        text = f"Box{space.shape} {space.dtype}"
        if isinstance(other, gym.spaces.Box) and (space.shape, space.dtype) == (
            other.shape,
            other.dtype,
        ):
            text += f" with bounds [{np.min(space.low):g}, {np.max(space.high):g}] (other bounds)"
        return text
    return str(space)


def scenario_spaces(env_id: str) -> tuple[gym.spaces.Box, gym.spaces.Discrete, str]:
    """The observation and action spaces and the scenario name of a registered env id.

    From its scenario file alone (no TL field is built): what ``bot eval`` checks a model
    against before it builds any env.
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

    What an env of those spaces returns with ``observation_features`` (equal to
    :func:`bot_env.envs.bot_env.observation_space` with the option, tested); ``obs_space``
    itself for None or a space that is not a Box.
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

    Returns ``(appended, expected, space)``: the features the agent must append itself, the
    features the model is checked against beyond the env's (None: none) and the space it must
    have. With a run record: the features it names, appended unless the env (built with
    ``env_features``) gives them itself; without one: the env's space, or, in an env of the
    default observation, the env's with any of
    :data:`~bot_env.sim.features.OBSERVATION_FEATURES` appended, whichever the model has.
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
    """A checked model.

    Attributes
    ----------
    model : Any
        The SB3 model.
    normalizer : VecNormalize or None
        Its statistics (None: raw observations).
    record : RunRecord or None
        Its run record.
    features : str or None
        The observation features the agent computes itself and appends to the env's
        observation (``"planner"``: a model trained with ``observation_features="planner"``
        acting in an env of the default observation); None: the env's observation is the
        model's.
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
        on other features than the env gives (its run record's ``env_kwargs``; without a
        record, whichever of them its space has) is checked against the env's space with
        them appended, and :attr:`LoadedModel.features` says the agent must compute them.

    Raises
    ------
    ConfigError
        One line naming the file, for a missing, unreadable or mismatched model, run record or
        statistics file.
    """
    from bot_env.registration import ALL_SCENARIO_IDS

    algo = check_algo(algo)
    path = Path(path)
    if not path.is_file():
        raise fail("model", str(path), "an existing model.zip from `bot train`")
    record = model_run_record(path)
    if record is None:
        warnings.warn(
            f"model: {path} has no run record (no run.json beside it, no record in a "
            "models/manifest.json): the scenario and the seeds it was trained on are not checked",
            UncheckedModelWarning,
            stacklevel=3,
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
    resolved = str(path.resolve())
    stamp = _stamp(path)
    model = _load_model(algo, resolved, stamp)
    features, expected, space = _agent_features(
        model.observation_space, obs_space, action_space, record, env_features
    )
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
    normalizer = None
    if normalize:
        stats = statistics_file(path)
        if stats is not None:
            normalizer = _load_normalizer(algo, resolved, stamp, str(stats), _stamp(stats))
        elif record is None or record.normalize is not False:
            names = " or ".join(str(q.relative_to(path.parent)) for q in stats_paths(path))
            raise ConfigError(
                f"model: {path} has no VecNormalize statistics beside it ({names}); allowed: "
                "the model with the vecnormalize.pkl it was trained with, or --no-normalize on "
                "`bot eval` (agent option 'normalize': false) to evaluate it on raw observations"
            )
    return LoadedModel(model, normalizer, record, features)


def check_model(
    algo: str, path: str | Path, env_id: str, normalize: bool = True
) -> RunRecord | None:
    """:func:`load_model` against a registered env id, from its scenario file (no env built).

    Returns the model's run record (None if it has none).
    """
    obs_space, action_space, scenario = scenario_spaces(env_id)
    return load_model(algo, path, obs_space, action_space, scenario, env_id, normalize).record


def _env_label(env: gym.Env | Mission, mission: Mission) -> str:
    """The env's id for messages (its spec's id, else its scenario's registered id or name)."""
    from bot_env.registration import ALL_SCENARIO_IDS

    spec = getattr(env, "spec", None)
    if spec is not None and getattr(spec, "id", None):
        return str(spec.id)
    name = mission.scenario.name
    return next((i for i, n in ALL_SCENARIO_IDS.items() if n == name), f"scenario {name!r}")


class RLAgent(Agent):
    """A trained SB3 policy as an :class:`~agents.base.Agent` (the planners' evaluation path).

    Parameters
    ----------
    env : gym.Env or Mission
        The env to act in (its spaces must be the model's), or its mission.
    path : str or Path
        ``model.zip`` of a run with its ``vecnormalize.pkl``, ``best_model.zip`` with its
        ``best_model.vecnormalize.pkl``, ``models/<algo>/<env>/<seed>.zip`` with its
        ``<seed>.vecnormalize.pkl``, or an rl-zoo3 model (:func:`statistics_file`).
    algo : str
        The algorithm (``ppo``, ``dqn``, ...).
    seed : int
        Unused by a deterministic policy; kept for the common agent signature.
    normalize : bool
        Normalize observations with the model's VecNormalize statistics (default; refused
        when they are missing, unless its run was trained without them); False: raw
        observations (``bot eval --no-normalize``).

    Attributes
    ----------
    run_record : RunRecord or None
        What the model was trained on (None: no run record, see :func:`model_run_record`).
    observation_features : str or None
        The features the agent appends to the env's observation (None: none).
    features : PlannerFeatures or None
        For a model trained on the planner's observation features
        (``observation_features="planner"`` in its run record's ``env_kwargs``: the
        ``maskable_ppo_planner`` models) acting in an env of the default observation, what
        computes them from the mission and the step's decision view
        (:meth:`model_observation`); None when the env's observation is the model's.

    Notes
    -----
    A planner-features model evaluates on the default envs of ``bot eval``, ``bot compare``
    and :func:`agents.experiments.evaluation.run_episode`, as ``maskable_ppo:PATH`` like any
    MaskablePPO model: the agent rebuilds, bit for bit, the observation
    ``gym.make(env_id, observation_features="planner")`` would have returned, from what an
    agent may see (the mission, and the carrier position, time index, action mask and belief
    of the decision view; ``tests/agents/rl/test_planner_features_policy.py``).
    """

    def __init__(
        self,
        env: gym.Env | Mission,
        path: str | Path,
        algo: str,
        seed: int = 0,
        normalize: bool = True,
    ) -> None:
        super().__init__(env, seed)
        env_features = None
        if isinstance(env, gym.Env):
            obs_space, action_space = env.observation_space, env.action_space
            env_features = getattr(env.unwrapped, "observation_features", None)
        else:
            obs_space = observation_space(self.mission.n_targets)
            action_space = gym.spaces.Discrete(self.mission.lattice.n_actions)
        loaded = load_model(
            algo,
            path,
            obs_space,
            action_space,
            self.mission.scenario.name,
            _env_label(env, self.mission),
            normalize,
            env_features,
        )
        self.model, self.normalizer = loaded.model, loaded.normalizer
        self.run_record = loaded.record
        self.observation_features = loaded.features
        self.features: PlannerFeatures | None = make_features(loaded.features, self.mission)
        self._model_dim = int(np.prod(self.model.observation_space.shape))
        self.algo = check_algo(algo)
        path = Path(path)
        self.name = f"{algo}:{path.parent.name}/{path.stem}"
        self._lstm_state: Any = None
        self._start = True

    @override
    def reset(self, observation: np.ndarray, info: Info) -> None:
        super().reset(observation, info)
        self._lstm_state = None
        self._start = True

    @override
    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
        action_masks: np.ndarray | None = None,
    ) -> tuple[np.ndarray | int, Any]:
        """SB3's interface (MaskablePPO: plus the mask).

        Bound to the env it acts in (built with it, or :meth:`bind`), the agent decides from
        that env's present decision view and raw observation, as every agent does (so a
        ``VecNormalize`` around the env changes nothing). Unbound (built from a Mission), a
        PPO, DQN, A2C or RecurrentPPO model decides from the ``observation`` given, and
        MaskablePPO needs ``action_masks``; a planner-features model (:attr:`features`) given
        a default observation needs the decision view to compute its features, so it must be
        bound.
        """
        obs = np.asarray(observation)
        batched = obs.ndim == 2
        if batched and obs.shape[0] != 1:
            raise fail(
                "observation",
                f"a batch of {obs.shape[0]}",
                "one observation per call (PerEnvAgents runs one agent per env)",
            )
        row = obs[0] if batched else obs
        if episode_start is not None and bool(np.any(episode_start)):
            self._episode_started = False
        info: dict[str, Any] = {}
        if self._views_from is not None:
            view = self.present_view()
            row, info = view[OBSERVATION_KEY], dict(view)
        elif self.features is not None and row.size != self._model_dim:
            self.present_view()  # raises: the features need the env's decision view
        if self.algo == "maskable_ppo":
            if action_masks is not None:
                info["action_mask"] = np.asarray(action_masks, dtype=bool).reshape(-1)
            elif "action_mask" not in info:
                raise fail(
                    "predict",
                    "a MaskablePPO agent with no env and no action_masks",
                    "action_masks=..., or an agent bound to its env (make_agent(spec, env))",
                )
        action = self.decide(row, info)
        return (np.array([action]), state) if batched else (action, state)

    def model_observation(self, observation: np.ndarray, info: Info) -> np.ndarray:
        """The observation the model was trained on, for the env's ``observation``.

        For a planner-features model (:attr:`features`) acting on a default observation
        (float32 (obs_dim,)): that observation with the planner features of the decision
        appended (float32 (obs_dim + n_actions,)), computed as ``BOTEnv`` computes them
        (:meth:`PlannerFeatures.features` on ``info``'s ``carrier_position``, ``time_index``,
        ``action_mask``, ``belief_mean``, ``belief_cov`` and ``belief_known``, cast to float32
        and clipped to their bounds), so equal bit for bit to the observation of
        ``gym.make(env_id, observation_features="planner")`` at the same step. Any other
        observation (already the model's: a default model, or an env built with the
        features) is returned as it is.
        """
        obs = np.asarray(observation)
        if self.features is None or obs.size == self._model_dim:
            return obs
        feats = self.features.features(
            np.array(info["carrier_position"], dtype=float)[None],
            np.array([int(info["time_index"])]),
            np.array(info["action_mask"], dtype=bool)[None],
            np.array(info["belief_mean"], dtype=float)[None],
            np.array(info["belief_cov"], dtype=float)[None],
            np.array(info["belief_known"], dtype=bool)[None],
        )[0]
        low, high = feature_bounds(self.observation_features, feats.shape[0])
        extra = np.clip(feats.astype(np.float32), low.astype(np.float32), high.astype(np.float32))
        return np.concatenate([obs.astype(np.float32, copy=False), extra])

    @override
    def act(self, observation: np.ndarray, info: Info) -> int:
        obs = self.model_observation(observation, info)
        if self.normalizer is not None:
            obs = self.normalizer.normalize_obs(obs)
        kwargs: dict[str, Any] = {"deterministic": True}
        if self.algo == "maskable_ppo":
            kwargs["action_masks"] = np.array(info["action_mask"], dtype=bool)
        if self.algo == "recurrent_ppo":
            kwargs["state"] = self._lstm_state
            kwargs["episode_start"] = np.array([self._start])
            self._start = False
        action, state = self.model.predict(obs, **kwargs)
        if self.algo == "recurrent_ppo":
            self._lstm_state = state
        return int(action)
