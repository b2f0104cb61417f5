"""The RL algorithms ``bot train`` knows, and their stable-baselines3 / sb3-contrib classes."""

from __future__ import annotations

import platform
from importlib import metadata
from typing import Any

from bot_env.validation import fail

#: algorithm names (``--algo``), the one list every command and file refers to
ALGOS = ("ppo", "dqn", "a2c", "maskable_ppo", "recurrent_ppo")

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


def variant_algo(name: str, field: str = "algo") -> tuple[str, dict[str, Any]]:
    """The algorithm and env overrides of an algorithm or variant name.

    Raises
    ------
    ConfigError
        Naming ``field`` for a name neither in :data:`ALGOS` nor in :data:`RL_VARIANTS`.
    """
    if name in RL_VARIANTS:
        spec = RL_VARIANTS[name]
        return str(spec["algo"]), dict(spec["env_kwargs"])
    if name not in ALGOS:
        raise fail(field, name, f"one of {list(ALGOS) + list(RL_VARIANTS)}")
    return name, {}


def check_algo(algo: Any, field: str = "algo") -> str:
    """``algo`` if it is one of :data:`ALGOS`, else a ConfigError naming ``field``."""
    if algo not in ALGOS:
        raise fail(field, algo, f"one of {list(ALGOS)}")
    return str(algo)


def algo_class(algo: str) -> Any:
    """The SB3 / sb3-contrib class of an algorithm name (imported on demand)."""
    check_algo(algo)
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
