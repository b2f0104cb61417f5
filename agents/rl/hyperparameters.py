"""Zoo-style hyperparameter files and the settings of a training run.

``configs/agents/<algo>.yaml`` is keyed by env id with a ``default:`` entry (rl-zoo3's layout),
parsed with ``yaml.safe_load`` (no ``eval``): ``policy_kwargs`` is a plain mapping
(``net_arch``, ``activation_fn`` by name). Besides the algorithm's own arguments a file may set
the run settings of :data:`RUN_DEFAULTS` (number of envs, normalization, evaluation schedule,
policy class).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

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


def load_hyperparameters(algo: str, env_id: str, path: str | Path | None = None) -> dict:
    """The hyperparameters of ``algo`` for ``env_id`` (zoo style).

    The file's ``default`` entry updated by the entry of ``env_id``. Raises ConfigError for a
    missing file or bad YAML.
    """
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
