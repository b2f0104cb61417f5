"""The RL algorithms ``bot train`` knows, and their stable-baselines3 / sb3-contrib classes."""

from __future__ import annotations

import platform
from importlib import metadata
from typing import Any

from bot_env.validation import fail

#: algorithm names (``--algo``), the one list every command and file refers to
ALGOS = ("ppo", "dqn", "a2c", "maskable_ppo", "recurrent_ppo")
#: the names rl-zoo3 users know our algorithms by: rl-zoo3's ``ppo_lstm`` (``rl_zoo3.utils.ALGOS``)
#: and sb3-contrib's ``ppo_mask`` (its module of MaskablePPO, which rl-zoo3 2.9 does not have);
#: accepted wherever an algorithm is named, and read as ours (:func:`canonical_algo`)
ZOO_ALIASES = {"ppo_lstm": "recurrent_ppo", "ppo_mask": "maskable_ppo"}

#: named variants of an algorithm: a row of its own in a comparison, trained with the base
#: algorithm's hyperparameters on a changed observation (``env_kwargs``), so that the row
#: measures the observation alone. ``maskable_ppo_planner``: MaskablePPO given, per action,
#: the expected next-step cost under the present belief (``bot_env.sim.features``).
RL_VARIANTS: dict[str, dict[str, Any]] = {
    "maskable_ppo_planner": {
        "algo": "maskable_ppo",
        "env_kwargs": {"observation_features": "planner"},
    },
}


def canonical_algo(name: Any) -> Any:
    """Our name of an algorithm: rl-zoo3's ``ppo_lstm`` / ``ppo_mask`` as ours, else ``name``.

    Anything that is not an alias of :data:`ZOO_ALIASES` is returned as it is (checked by
    the caller).
    """
    return ZOO_ALIASES.get(name, name) if isinstance(name, str) else name


def allowed_algos() -> str:
    """The algorithm names a message lists: ours, then rl-zoo3's aliases."""
    aliases = ", ".join(f"{zoo} (= {ours})" for zoo, ours in ZOO_ALIASES.items())
    return f"one of {list(ALGOS)}, or rl-zoo3's {aliases}"


def variant_algo(name: str, field: str = "algo") -> tuple[str, dict[str, Any]]:
    """The algorithm and env overrides of an algorithm (or rl-zoo3 alias) or variant name.

    Raises
    ------
    ConfigError
        Naming ``field`` for a name neither in :data:`ALGOS`, :data:`ZOO_ALIASES` nor in
        :data:`RL_VARIANTS`.
    """
    if name in RL_VARIANTS:
        spec = RL_VARIANTS[name]
        return str(spec["algo"]), dict(spec["env_kwargs"])
    algo = canonical_algo(name)
    if algo not in ALGOS:
        raise fail(field, name, f"{allowed_algos()}, or a variant from {list(RL_VARIANTS)}")
    return str(algo), {}


def check_algo(algo: Any, field: str = "algo") -> str:
    """Our name of ``algo`` (one of :data:`ALGOS` or :data:`ZOO_ALIASES`), else a ConfigError."""
    name = canonical_algo(algo)
    if name not in ALGOS:
        raise fail(field, algo, allowed_algos())
    return str(name)


def algo_class(algo: str) -> Any:
    """The SB3 / sb3-contrib class of an algorithm name (imported on demand)."""
    algo = check_algo(algo)
    if algo in ("ppo", "dqn", "a2c"):
        import stable_baselines3 as sb3

        return {"ppo": sb3.PPO, "dqn": sb3.DQN, "a2c": sb3.A2C}[algo]
    import sb3_contrib

    contrib = {"maskable_ppo": sb3_contrib.MaskablePPO, "recurrent_ppo": sb3_contrib.RecurrentPPO}
    return contrib[algo]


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
