"""Hyperparameter files in rl-zoo3's format (docs/rl.md), and the settings of a training run.

Reading (:func:`load_hyperparameters`) follows rl-zoo3's ``read_hyperparameters``; zoo strings
are parsed, never evaluated (:mod:`agents.rl.zoo`). ``policy_kwargs`` may also be a mapping
with ``activation_fn`` by name (as Optuna's ``best.yaml`` writes it).

``bot train``'s own options ``eval_freq``, ``eval_episodes``, ``vec`` (:data:`BOT_TRAIN_KEYS`,
which rl-zoo3 would pass to the algorithm) sit in the top-level section ``bot_train``, keyed by
env id or ``default``; rl-zoo3 reads only its env's entry, so the file loads there as it is. An
entry may still set them (older files; the entry wins). A run's ``config.yaml`` is such a file
(the older format with ``algo``, ``env``, ``hyperparameters`` at the top is read too).
"""

from __future__ import annotations

import copy
import difflib
import inspect
import re
import types
import typing
from collections.abc import Collection
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from bot_env.paths import config_dir
from bot_env.validation import ConfigError, as_choice, as_int, fail

#: run settings (not algorithm arguments) and their defaults, defined once
RUN_DEFAULTS: dict[str, Any] = {
    "n_timesteps": None,  # training steps (bot train -n overrides)
    "n_envs": 8,
    "normalize": True,  # VecNormalize of observations and rewards (or a mapping of its options)
    "policy": None,  # MlpPolicy, or MlpLstmPolicy for recurrent_ppo
    "env_kwargs": None,  # scenario overrides (bot train --env-kwargs updates them)
    "eval_freq": 10_000,  # bot train only (rl-zoo3: --eval-freq); <= 0: no evaluation
    "eval_episodes": 10,  # bot train only (rl-zoo3: --eval-episodes)
    "vec": "dummy",  # bot train only: training envs (rl-zoo3: --vec-env)
}
#: ``bot train``'s own run settings, which rl-zoo3 takes on its command line (``--eval-freq``,
#: ``--eval-episodes``, ``--vec-env``) and not in an entry
BOT_TRAIN_KEYS = ("eval_freq", "eval_episodes", "vec")
#: the top-level section of a hyperparameter file that holds :data:`BOT_TRAIN_KEYS` per env id
#: (or ``default``); rl-zoo3 never reads it
BOT_TRAIN_SECTION = "bot_train"
#: training envs: SB3's DummyVecEnv or SubprocVecEnv of BOTEnvs, or the native vector env
VEC_KINDS = ("dummy", "subproc", "native")
#: evaluation envs of a run reset with seed EVAL_SEED_OFFSET + training seed
EVAL_SEED_OFFSET = 1_000_000
ACTIVATIONS = ("tanh", "relu", "elu", "leaky_relu")
#: arguments rl-zoo3 reads ``lin_<x>`` (a linear schedule from x to 0) in
SCHEDULE_KEYS = ("learning_rate", "clip_range", "clip_range_vf")
#: rl-zoo3 keys ``bot train`` does not support, and why
UNSUPPORTED_ZOO_KEYS = {
    "env_wrapper": "the scenarios need no gym wrapper",
    "vec_env_wrapper": "the scenarios need no VecEnv wrapper",
    "frame_stack": "no frame stacking (the observation holds the TMA estimate)",
    "callback": "bot train sets its own callbacks",
    "monitor_kwargs": "bot train sets its own Monitor",
    "noise_type": "the action space is discrete",
    "noise_std": "the action space is discrete",
    "replay_buffer_class": "DQN's own replay buffer",
}
_RUN_FILE_KEYS = ("algo", "env", "hyperparameters")  # a pre-zoo-format run's config.yaml


@dataclass(frozen=True)
class RunSettings:
    """How a training run is set up (from a hyperparameter entry's run keys)."""

    n_envs: int
    normalize: bool
    eval_freq: int
    eval_episodes: int
    policy: str
    vec: str = "dummy"
    n_timesteps: int | None = None
    #: VecNormalize options beyond SB3's defaults (``normalize: "dict(norm_reward=False)"``)
    normalize_kwargs: dict[str, Any] = field(default_factory=dict, hash=False)
    #: scenario overrides of the entry
    env_kwargs: dict[str, Any] = field(default_factory=dict, hash=False)


#: constructor arguments ``bot train`` sets itself, and where they come from
SET_BY_TRAIN = {
    "env": "--env",
    "seed": "--seed",
    "verbose": "--verbose",
    "tensorboard_log": "--tensorboard-log",
    "device": "bot train (cpu)",
    "_init_setup_model": "stable-baselines3",
}
#: policy constructor arguments SB3 sets itself
SET_BY_SB3 = ("observation_space", "action_space", "lr_schedule")
#: the YAML scalar types a constructor annotation may name, and how an error message says it
_KINDS: dict[Any, str] = {
    bool: "true or false",
    int: "an integer",
    float: "a number",
    str: "a string",
    type(None): "null",
}
_SCHEDULE = re.compile(r"lin_([-+0-9.eE]+)")
#: integer constructor arguments and their least value (below it SB3 asserts, raises deep in
#: training or silently never learns), with what the least value means where it is not 1
INTEGER_MINIMA: dict[str, tuple[int, str]] = {
    "n_steps": (1, ""),
    "batch_size": (1, ""),
    "n_epochs": (1, ""),
    "buffer_size": (1, ""),
    "learning_starts": (0, " (0: updates from the first step)"),
    "train_freq": (1, ""),
    "gradient_steps": (1, ", or -1 (as many gradient steps as env steps collected)"),
    "target_update_interval": (1, ""),
    "stats_window_size": (1, ""),
    "sde_sample_freq": (-1, " (-1: only at the start of a rollout)"),
}
#: algorithms that normalize advantages per minibatch (``normalize_advantage``, default true)
_ADVANTAGE_NORMALIZING = ("ppo", "maskable_ppo", "recurrent_ppo")
_TRAIN_FREQ_UNITS = ("step", "episode")


def hyperparameter_file(algo: str, path: str | Path | None = None) -> Path:
    """The hyperparameter file of ``algo``: ``path``, else ``configs/agents/<algo>.yaml``."""
    return Path(path) if path else config_dir() / "agents" / f"{algo}.yaml"


def _read_yaml(path: Path) -> Any:
    if not path.is_file():
        raise fail("config", str(path), "an existing hyperparameter YAML file")
    try:
        return yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        msg = " ".join(str(err).split())
        raise ConfigError(f"config: {path} is not valid YAML: {msg}") from None


def _old_run_config(spec: dict[str, Any], env_id: str, path: Path) -> dict[str, Any]:
    """The entry of a pre-zoo-format run ``config.yaml`` (``hyperparameters`` nested)."""
    if spec.get("env") != env_id:
        raise fail(
            f"config: {path}: env", spec.get("env"), f"{env_id} (this run's config is for its env)"
        )
    hyper = spec.get("hyperparameters") or {}
    if not isinstance(hyper, dict):
        raise fail(f"config: {path}: hyperparameters", hyper, "a mapping")
    entry = {k: spec[k] for k in RUN_DEFAULTS if k in spec}
    entry.update(hyper)
    return entry


def load_hyperparameters(algo: str, env_id: str, path: str | Path | None = None) -> dict:
    """The hyperparameter entry of ``algo`` for ``env_id``, as the file holds it (a copy).

    The entry of ``env_id``, else the ``default`` entry, over the file's ``bot_train`` options
    for ``env_id`` (else its ``default``; see the module docstring); a run's own
    ``config.yaml`` of either format.

    Raises
    ------
    ConfigError
        For a missing file, bad YAML, a file without an entry for ``env_id`` or ``default``
        (naming the entries it has), or a ``bot_train`` section with other keys than
        :data:`BOT_TRAIN_KEYS`.
    """
    path = hyperparameter_file(algo, path)
    spec = _read_yaml(path)
    if spec is None:
        spec = {}
    if not isinstance(spec, dict):
        raise fail("config", path.name, "a mapping keyed by env id (rl-zoo3's format)")
    if all(k in spec for k in _RUN_FILE_KEYS):
        return _old_run_config(spec, env_id, path)
    key = env_id if env_id in spec else "default" if "default" in spec else None
    if key is None or key == BOT_TRAIN_SECTION:
        entries = sorted(str(k) for k in spec if k != BOT_TRAIN_SECTION)
        raise ConfigError(
            f"config: {path} has no entry for {env_id} and no 'default' entry (its entries: "
            f"{entries}); allowed: a mapping keyed by env id, as rl-zoo3's hyperparams/{algo}.yml"
        )
    entry = spec[key]
    if entry is None:
        entry = {}
    if not isinstance(entry, dict):
        raise fail(f"config: {path}: {key}", entry, "a mapping of hyperparameters")
    return {**_bot_train_options(spec.get(BOT_TRAIN_SECTION), env_id, path), **copy.deepcopy(entry)}


def _bot_train_options(section: Any, env_id: str, path: Path) -> dict[str, Any]:
    """The ``bot_train`` options of a file for ``env_id`` (else its ``default``; ``{}``: none)."""
    if section is None:
        return {}
    where = f"config: {path}: {BOT_TRAIN_SECTION}"
    if not isinstance(section, dict):
        raise fail(where, section, f"a mapping keyed by env id (or default) of {BOT_TRAIN_KEYS}")
    key = env_id if env_id in section else "default" if "default" in section else None
    options = {} if key is None else section[key] or {}
    if not isinstance(options, dict):
        raise fail(f"{where}.{key}", options, f"a mapping of options from {list(BOT_TRAIN_KEYS)}")
    for k, value in options.items():
        if k not in BOT_TRAIN_KEYS:
            allowed = (
                f"one of {list(BOT_TRAIN_KEYS)} (bot train's own options; the rest go in the entry)"
            )
            raise fail(f"{where}.{key}.{k}", value, allowed)
    return dict(options)


def bot_train_section(env_id: str, settings: RunSettings) -> dict[str, Any]:
    """A run's ``bot_train`` section for its ``config.yaml``: its :data:`BOT_TRAIN_KEYS`."""
    return {env_id: {k: getattr(settings, k) for k in BOT_TRAIN_KEYS}}


def _normalize(value: Any) -> tuple[bool, dict[str, Any]]:
    """``normalize`` as rl-zoo3 reads it: true/false, or VecNormalize options (mapping, string)."""
    from stable_baselines3.common.vec_env import VecNormalize

    if isinstance(value, (bool, np.bool_)):
        return bool(value), {}
    allowed_forms = (
        "true or false, or VecNormalize options as a mapping or as rl-zoo3's string, e.g. "
        '"dict(norm_obs=True, norm_reward=False)"'
    )
    given = value
    if isinstance(value, str):
        from agents.rl.zoo import parse_expression

        try:
            value = parse_expression(value, "normalize")
        except ConfigError:
            raise fail("normalize", given, allowed_forms) from None
    if not isinstance(value, dict):
        raise fail("normalize", given, allowed_forms)
    own = ("self", "venv", "training", "gamma")  # training and gamma: set by bot train
    allowed = [n for n in inspect.signature(VecNormalize.__init__).parameters if n not in own]
    for k in value:
        if k not in allowed:
            raise fail(f"normalize: {k}", value[k], f"a VecNormalize option from {allowed}")
    return True, dict(value)


def _env_kwargs(value: Any) -> dict[str, Any]:
    if value is None:
        return {}
    if isinstance(value, str):
        from agents.rl.zoo import parse_expression

        value = parse_expression(value, "env_kwargs")
    if not isinstance(value, dict):
        raise fail("env_kwargs", value, "a mapping of scenario overrides")
    return dict(value)


def split_run_settings(algo: str, params: dict[str, Any]) -> tuple[RunSettings, dict[str, Any]]:
    """Separate the run settings from the algorithm's arguments.

    Returns
    -------
    settings : RunSettings
        With :data:`RUN_DEFAULTS` where the entry is silent.
    algo_params : dict
        The remaining keys, for the algorithm's constructor (as the file holds them).

    Raises
    ------
    ConfigError
        For a bad run setting, or an rl-zoo3 key ``bot train`` does not support.
    """
    rest = dict(params)
    for key, why in UNSUPPORTED_ZOO_KEYS.items():
        if key in rest:
            raise fail(key, rest[key], f"not in a bot train hyperparameter entry ({why})")
    run = {k: rest.pop(k, default) for k, default in RUN_DEFAULTS.items()}
    policy = run["policy"] or ("MlpLstmPolicy" if algo == "recurrent_ppo" else "MlpPolicy")
    if not isinstance(policy, str):
        raise fail("policy", policy, "the name of a policy class, e.g. 'MlpPolicy'")
    normalize, normalize_kwargs = _normalize(run["normalize"])
    n_timesteps = run["n_timesteps"]
    settings = RunSettings(
        n_envs=as_int(run["n_envs"], "n_envs", ge=1),
        normalize=normalize,
        eval_freq=as_int(run["eval_freq"], "eval_freq"),
        eval_episodes=as_int(run["eval_episodes"], "eval_episodes", ge=1),
        policy=str(policy),
        vec=as_choice(run["vec"], "vec", VEC_KINDS),
        n_timesteps=None if n_timesteps is None else as_int(n_timesteps, "n_timesteps", ge=1),
        normalize_kwargs=normalize_kwargs,
        env_kwargs=_env_kwargs(run["env_kwargs"]),
    )
    return settings, rest


def run_settings(algo: str, env_id: str, path: str | Path | None = None) -> RunSettings:
    """The run settings of ``algo`` on ``env_id`` (see :func:`split_run_settings`)."""
    return split_run_settings(algo, load_hyperparameters(algo, env_id, path))[0]


def policy_kwargs(spec: dict | str | None) -> dict:
    """``policy_kwargs`` for SB3, from rl-zoo3's string (parsed, never evaluated) or a mapping.

    In a mapping, ``activation_fn`` may name one of :data:`ACTIVATIONS`.
    """
    if not spec:
        return {}
    import torch.nn as nn

    if isinstance(spec, str):
        from agents.rl.zoo import parse_expression

        spec = parse_expression(spec, "policy_kwargs")
    if not isinstance(spec, dict):
        raise fail("policy_kwargs", spec, "a mapping of policy arguments, or rl-zoo3's dict(...)")
    out = dict(spec)
    if isinstance(out.get("activation_fn"), str):
        name = out["activation_fn"]
        if name not in ACTIVATIONS:
            raise fail("policy_kwargs.activation_fn", name, f"one of {list(ACTIVATIONS)}")
        classes = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU, "leaky_relu": nn.LeakyReLU}
        out["activation_fn"] = classes[name]
    return out


def _schedule_start(value: Any) -> float | None:
    """The start of a ``lin_<x>`` schedule string; None for anything that is not a string."""
    if not isinstance(value, str):
        return None
    match = _SCHEDULE.fullmatch(value.strip())
    try:
        return float(match.group(1)) if match else float("nan")
    except ValueError:
        return float("nan")


def algorithm_arguments(params: dict[str, Any]) -> dict[str, Any]:
    """An entry's algorithm arguments as SB3 takes them (``policy_kwargs`` left out).

    ``lin_<x>`` becomes ``LinearSchedule(x, 0, 1)`` (rl-zoo3's), a ``train_freq`` list a tuple.
    """
    from stable_baselines3.common.utils import LinearSchedule

    out = {k: v for k, v in params.items() if k != "policy_kwargs"}
    for key in SCHEDULE_KEYS:
        start = _schedule_start(out.get(key))
        if start is not None:
            out[key] = LinearSchedule(start, 0.0, 1.0)
    if isinstance(out.get("train_freq"), list):
        out["train_freq"] = tuple(out["train_freq"])
    return out


def _kinds(annotation: Any) -> tuple[list[Any], bool] | None:
    """The YAML scalar types an annotation allows, and whether it allows others (None: unknown)."""
    if annotation is inspect.Parameter.empty or isinstance(annotation, str):
        return None
    union = typing.get_origin(annotation) in (typing.Union, types.UnionType)
    members = typing.get_args(annotation) if union else (annotation,)
    if any(m is Any for m in members):
        return None
    simple = [m for m in members if m in _KINDS]
    return simple, len(simple) < len(members)


def _type_problem(value: Any, annotation: Any) -> str | None:
    """What a value of the wrong basic type should have been (None: fine or unknown)."""
    kinds = _kinds(annotation)
    if kinds is None:
        return None
    simple, other = kinds
    scalar = value is None or isinstance(value, (bool, int, float, str, np.generic))
    if not scalar:  # a list or mapping: only a plain scalar annotation rules it out
        ok = other
    elif isinstance(value, (bool, np.bool_)):
        ok = bool in simple
    elif isinstance(value, (int, np.integer)):
        ok = int in simple or float in simple
    elif isinstance(value, (float, np.floating)):
        ok = float in simple
    elif isinstance(value, str):
        ok = str in simple
    else:
        ok = type(None) in simple
    if ok:
        return None
    if simple:
        return " or ".join(_KINDS[m] for m in simple)
    return f"a value of type {annotation} (not a plain YAML value)"


def _check_arguments(
    values: dict[str, Any],
    signature: inspect.Signature,
    where: str,
    owner: str,
    reserved: dict[str, str],
    also: tuple[str, ...] = (),
) -> None:
    """Names and basic types of ``values`` against a constructor's ``signature``.

    ``also``: the other names a file may hold at this level (listed in messages, not checked).
    """
    named = {
        n: p
        for n, p in signature.parameters.items()
        if n != "self" and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
    }
    open_ended = any(p.kind == p.VAR_KEYWORD for p in signature.parameters.values())
    allowed = sorted(
        n for n in named if n not in reserved and n not in also and not n.startswith("_")
    )
    for key, value in values.items():
        if key in reserved:
            raise ConfigError(
                f"{where}: {key}: got {value!r}; allowed: not in a hyperparameter file "
                f"({key} is set by {reserved[key]})"
            )
        if key not in named:
            if open_ended:
                continue
            close = difflib.get_close_matches(str(key), [*allowed, *also], n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            settings = f", or a run setting from {list(also)}" if also else ""
            raise ConfigError(
                f"{where}: unknown hyperparameter {key!r} for {owner}{hint}; allowed: "
                f"{allowed}{settings}"
            )
        start = _schedule_start(value) if key in SCHEDULE_KEYS else None
        if start is not None:
            if not np.isfinite(start) or start < 0:
                raise fail(f"{where}: {key}", value, "a number, or lin_<number> (rl-zoo3's form)")
            continue
        problem = _type_problem(value, named[key].annotation)
        if problem is not None:
            raise fail(f"{where}: {key}", value, problem)


def check_hyperparameters(
    algo: str,
    settings: RunSettings,
    params: dict[str, Any],
    source: str | Path,
    overrides: Collection[str] = (),
    override_source: str = "--hyperparams",
) -> None:
    """Check a run's algorithm arguments before anything is built or trained.

    Each name of ``params`` must be an argument of the algorithm's constructor that
    ``bot train`` does not set itself (:data:`SET_BY_TRAIN`), each ``policy_kwargs`` name an
    argument of the policy class, each value of the basic type its annotation names where
    it names one (``lin_<x>`` for a schedule), and each integer argument of
    :data:`INTEGER_MINIMA` at least its least value.

    Parameters
    ----------
    algo : str
        The algorithm.
    settings : RunSettings
        The run settings (for the policy class).
    params : dict
        The algorithm's arguments, ``policy_kwargs`` as the file holds them.
    source : str or Path
        The hyperparameter file, for messages.
    overrides : collection of str
        The keys of ``params`` that come from the command line, named ``override_source`` in
        messages.
    override_source : str
        How messages name where ``overrides`` come from.

    Raises
    ------
    ConfigError
        One line naming the file (or ``--hyperparams``), the key, the value and what is allowed
        (with the closest allowed name for a typo).
    """
    from agents.rl.algorithms import algo_class

    cls = algo_class(algo)
    aliases: dict[str, Any] = dict(getattr(cls, "policy_aliases", {}))
    if settings.policy not in aliases:
        where = override_source if "policy" in overrides else str(source)
        raise fail(f"{where}: policy", settings.policy, f"one of {sorted(aliases)} for {algo}")
    signature = inspect.signature(cls.__init__)
    for keys, where in (
        ([k for k in params if k not in overrides], str(source)),
        ([k for k in params if k in overrides], override_source),
    ):
        rest = {k: params[k] for k in keys if k != "policy_kwargs"}
        _check_arguments(rest, signature, where, algo, SET_BY_TRAIN, tuple(RUN_DEFAULTS))
        _check_integer_ranges(algo, settings, params, rest, where)
        if "policy_kwargs" in keys and params["policy_kwargs"] is not None:
            policy = aliases[settings.policy]
            _check_policy_kwargs(params["policy_kwargs"], policy, where, settings.policy, algo)


def _check_integer_ranges(
    algo: str, settings: RunSettings, params: dict[str, Any], values: dict[str, Any], where: str
) -> None:
    """The ranges of the integer arguments in ``values`` (:data:`INTEGER_MINIMA`).

    Their types are checked already (:func:`_check_arguments`: a boolean or a float is no
    integer). ``params`` (all of the run's arguments) tells whether advantages are normalized.
    """
    normalized = algo in _ADVANTAGE_NORMALIZING and params.get("normalize_advantage", True)
    for key, value in values.items():
        if key not in INTEGER_MINIMA or value is None:  # batch_size None: the whole rollout
            continue
        field = f"{where}: {key}"
        if key == "train_freq" and isinstance(value, (list, tuple)):
            _check_train_freq(value, field)
            continue
        least, meaning = INTEGER_MINIMA[key]
        if key == "batch_size" and normalized:
            least, meaning = 2, " (advantages are normalized per minibatch; 1 only with "
            meaning += "normalize_advantage: false)"
        ok = isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
        if not ok or (value < least and not (key == "gradient_steps" and value == -1)):
            raise fail(field, value, f"an integer >= {least}{meaning}")
    n_steps = params.get("n_steps", 1)
    if normalized and "n_steps" in values and n_steps * settings.n_envs < 2:
        raise fail(
            f"{where}: n_steps",
            n_steps,
            f"an integer with n_steps * n_envs >= 2 (n_envs: {settings.n_envs}; advantages are "
            "normalized over the rollout; 1 only with normalize_advantage: false)",
        )


def _check_train_freq(value: list[Any] | tuple[Any, ...], field: str) -> None:
    """``train_freq`` as ``[frequency, unit]``: an integer >= 1 and ``step`` or ``episode``."""
    allowed = f"an integer >= 1, or [an integer >= 1, one of {list(_TRAIN_FREQ_UNITS)}]"
    if len(value) != 2 or value[1] not in _TRAIN_FREQ_UNITS:
        raise fail(field, value, allowed)
    freq = value[0]
    if isinstance(freq, (bool, np.bool_)) or not isinstance(freq, (int, np.integer)) or freq < 1:
        raise fail(field, value, allowed)


def _check_policy_kwargs(spec: Any, policy: Any, where: str, name: str, algo: str) -> None:
    """``policy_kwargs`` (a mapping, or rl-zoo3's string) against the ``policy`` class."""
    if not isinstance(spec, (dict, str)):
        raise fail(f"{where}: policy_kwargs", spec, "a mapping of policy arguments")
    try:
        parsed = policy_kwargs(spec)
    except ConfigError as err:
        raise ConfigError(f"{where}: {err}") from None
    _check_arguments(
        parsed,
        inspect.signature(policy.__init__),
        f"{where}: policy_kwargs",
        f"{name} of {algo}",
        dict.fromkeys(SET_BY_SB3, "stable-baselines3"),
    )


def zoo_entry(
    settings: RunSettings, params: dict[str, Any], n_timesteps: int, normalize: Any = None
) -> dict[str, Any]:
    """A run's entry as rl-zoo3 reads it: run keys first, ``policy_kwargs`` as its string.

    Parameters
    ----------
    settings : RunSettings
        The run's settings (``bot train``'s own options are not written).
    params : dict
        The algorithm's arguments, as the file holds them.
    n_timesteps : int
        The run's training steps.
    normalize : bool, str, dict or None
        ``normalize`` as the file gave it (None: ``settings.normalize``).
    """
    entry: dict[str, Any] = {
        "n_timesteps": int(n_timesteps),
        "policy": settings.policy,
        "n_envs": settings.n_envs,
        "normalize": settings.normalize if normalize is None else normalize,
    }
    if settings.env_kwargs:
        entry["env_kwargs"] = settings.env_kwargs
    entry.update({k: _plain(v) for k, v in params.items() if k != "policy_kwargs"})
    if params.get("policy_kwargs"):
        from agents.rl.zoo import render_expression

        entry["policy_kwargs"] = render_expression(
            policy_kwargs(params["policy_kwargs"]), "policy_kwargs"
        )
    return entry


def _plain(value: Any) -> Any:
    """A YAML-safe copy of a value (numpy scalars as Python, tuples as lists)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value
