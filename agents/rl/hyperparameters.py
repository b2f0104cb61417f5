"""Zoo-style hyperparameter files and the settings of a training run.

``configs/agents/<algo>.yaml`` is keyed by env id with a ``default:`` entry (rl-zoo3's layout),
parsed with ``yaml.safe_load`` (no ``eval``): ``policy_kwargs`` is a plain mapping
(``net_arch``, ``activation_fn`` by name). Besides the algorithm's own arguments a file may set
the run settings of :data:`RUN_DEFAULTS` (number of envs, normalization, evaluation schedule,
policy class). :func:`check_hyperparameters` checks a file's entry against the algorithm's
constructor and its policy's before anything is trained (unknown or reserved names, and the
basic type of each value from the constructor's annotations).
"""

from __future__ import annotations

import difflib
import inspect
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from bot_env.paths import config_dir
from bot_env.validation import ConfigError, as_choice, as_int, fail

#: run settings (not algorithm arguments) and their defaults, defined once
RUN_DEFAULTS: dict[str, Any] = {
    "n_envs": 8,
    "normalize": True,
    "eval_freq": 10_000,
    "eval_episodes": 10,
    "policy": None,  # MlpPolicy, or MlpLstmPolicy for recurrent_ppo
    "vec": "dummy",  # training envs: SB3's DummyVecEnv of BOTEnvs, or the native vector env
}
VEC_KINDS = ("dummy", "native")
#: evaluation envs of a run reset with seed EVAL_SEED_OFFSET + training seed
EVAL_SEED_OFFSET = 1_000_000
ACTIVATIONS = ("tanh", "relu", "elu", "leaky_relu")


@dataclass(frozen=True)
class RunSettings:
    """How a training run is set up (from a hyperparameter file's run keys)."""

    n_envs: int
    normalize: bool
    eval_freq: int
    eval_episodes: int
    policy: str
    vec: str = "dummy"


#: constructor arguments ``bot train`` sets itself, and where they come from
SET_BY_TRAIN = {
    "env": "--env",
    "seed": "--seed",
    "verbose": "bot train",
    "tensorboard_log": "bot train (runs/<algo>/<env>/<seed>/tb)",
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


def hyperparameter_file(algo: str, path: str | Path | None = None) -> Path:
    """The hyperparameter file of ``algo``: ``path``, else ``configs/agents/<algo>.yaml``."""
    return Path(path) if path else config_dir() / "agents" / f"{algo}.yaml"


def load_hyperparameters(algo: str, env_id: str, path: str | Path | None = None) -> dict:
    """The hyperparameters of ``algo`` for ``env_id`` (zoo style).

    The file's ``default`` entry updated by the entry of ``env_id``. Raises ConfigError for a
    missing file or bad YAML.
    """
    path = hyperparameter_file(algo, path)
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


def split_run_settings(algo: str, params: dict[str, Any]) -> tuple[RunSettings, dict[str, Any]]:
    """Separate the run settings from the algorithm's arguments.

    Returns
    -------
    settings : RunSettings
        With :data:`RUN_DEFAULTS` where the file is silent.
    algo_params : dict
        The remaining keys, for the algorithm's constructor.
    """
    rest = dict(params)
    run = {k: rest.pop(k, default) for k, default in RUN_DEFAULTS.items()}
    policy = run["policy"] or ("MlpLstmPolicy" if algo == "recurrent_ppo" else "MlpPolicy")
    if not isinstance(policy, str):
        raise fail("policy", policy, "the name of a policy class, e.g. 'MlpPolicy'")
    if not isinstance(run["normalize"], (bool, np.bool_)):
        raise fail("normalize", run["normalize"], "true or false")
    settings = RunSettings(
        n_envs=as_int(run["n_envs"], "n_envs", ge=1),
        normalize=bool(run["normalize"]),
        eval_freq=as_int(run["eval_freq"], "eval_freq", ge=1),
        eval_episodes=as_int(run["eval_episodes"], "eval_episodes", ge=1),
        policy=str(policy),
        vec=as_choice(run["vec"], "vec", VEC_KINDS),
    )
    return settings, rest


def run_settings(algo: str, env_id: str, path: str | Path | None = None) -> RunSettings:
    """The run settings of ``algo`` on ``env_id`` (see :func:`split_run_settings`)."""
    return split_run_settings(algo, load_hyperparameters(algo, env_id, path))[0]


def policy_kwargs(spec: dict | None) -> dict:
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


def plain_policy_kwargs(kwargs: dict) -> dict:
    """``policy_kwargs`` as YAML can hold them (classes by name)."""
    return {k: (v.__name__ if isinstance(v, type) else v) for k, v in kwargs.items()}


def _kinds(annotation: Any) -> tuple[list[Any], bool] | None:
    """The YAML scalar types an annotation allows, and whether it allows other things too.

    None when it says nothing checkable (no annotation, a string annotation, ``Any``).
    """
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
        problem = _type_problem(value, named[key].annotation)
        if problem is not None:
            raise fail(f"{where}: {key}", value, problem)


def check_hyperparameters(
    algo: str, settings: RunSettings, params: dict[str, Any], source: str | Path
) -> None:
    """Check a run's algorithm arguments before anything is built or trained.

    Each name of ``params`` must be an argument of the algorithm's constructor
    (``inspect.signature(cls.__init__)``) that ``bot train`` does not set itself
    (:data:`SET_BY_TRAIN`), each ``policy_kwargs`` name an argument of the policy class of
    ``settings.policy``, and each value of the basic type its annotation names (a number, an
    integer, true/false, a string, null) where it names one.

    Parameters
    ----------
    algo : str
        The algorithm.
    settings : RunSettings
        The run settings (for the policy class).
    params : dict
        The algorithm's arguments, ``policy_kwargs`` as in YAML (``activation_fn`` by name).
    source : str or Path
        The hyperparameter file, for messages.

    Raises
    ------
    ConfigError
        One line naming the file, the key, the value and what is allowed (with the closest
        allowed name for a typo).
    """
    from agents.rl.algorithms import algo_class

    cls = algo_class(algo)
    where = str(source)
    aliases: dict[str, Any] = dict(getattr(cls, "policy_aliases", {}))
    if settings.policy not in aliases:
        raise fail(f"{where}: policy", settings.policy, f"one of {sorted(aliases)} for {algo}")
    rest = {k: v for k, v in params.items() if k != "policy_kwargs"}
    _check_arguments(
        rest, inspect.signature(cls.__init__), where, algo, SET_BY_TRAIN, tuple(RUN_DEFAULTS)
    )
    spec = params.get("policy_kwargs")
    if spec is None:
        return
    if not isinstance(spec, dict):
        raise fail(f"{where}: policy_kwargs", spec, "a mapping of policy arguments")
    _check_arguments(
        policy_kwargs(spec),
        inspect.signature(aliases[settings.policy].__init__),
        f"{where}: policy_kwargs",
        f"{settings.policy} of {algo}",
        dict.fromkeys(SET_BY_SB3, "stable-baselines3"),
    )
