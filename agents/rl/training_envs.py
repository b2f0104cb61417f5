"""The envs of a training run: the training VecEnv, its VecNormalize, the evaluation env."""

from __future__ import annotations

import functools
import warnings
from typing import Any

from agents.rl.hyperparameters import EVAL_SEED_OFFSET, RunSettings
from bot_env.validation import ConfigError, fail

#: the env's warning for a replaced infeasible action (PPO, DQN, A2C: no masks)
INFEASIBLE_WARNING = r"BOT(Vector)?Env: action .* is infeasible"


def training_env_kwargs(env_id: str, env_kwargs: dict[str, Any] | None) -> dict[str, Any]:
    """The env overrides of a training run: the user's, plus the numba UKF with TMA.

    The numba UKF equals filterpy to ~1e-8 (tests/bot_env/tma/test_tma.py) and makes the TMA
    scenarios about 5x faster to simulate; evaluation keeps the configured kernel.
    """
    from bot_env.registration import ALL_SCENARIO_IDS
    from bot_env.scenario import read_scenario_dict

    kwargs = dict(env_kwargs or {})
    name = ALL_SCENARIO_IDS.get(env_id)
    if name and read_scenario_dict(name).get("tma") and "tma" not in kwargs:
        kwargs["tma"] = {"kernel": "numba"}
    return kwargs


def check_env_kwargs(env_id: str, env_kwargs: dict[str, Any]) -> None:
    """Validate scenario overrides against the scenario file, before any env is built.

    BOTEnv's own arguments (``field_cache``, ...) are left to BOTEnv. Raises ConfigError
    naming the field.
    """
    import inspect

    from bot_env.envs.bot_env import BOTEnv
    from bot_env.registration import ALL_SCENARIO_IDS
    from bot_env.scenario import load_scenario

    params = inspect.signature(BOTEnv.__init__).parameters
    own = {n for n, p in params.items() if p.kind == p.POSITIONAL_OR_KEYWORD} - {"self"}
    if env_kwargs.get("render_mode") is not None:
        raise fail("env_kwargs: render_mode", env_kwargs["render_mode"], "None for training")
    overrides = {k: v for k, v in env_kwargs.items() if k not in own}
    if env_id in ALL_SCENARIO_IDS:
        try:
            load_scenario(ALL_SCENARIO_IDS[env_id], overrides or None)
        except ConfigError as err:
            raise ConfigError(f"env_kwargs: {err}") from None


def make_bot_env(env_id: str, **kwargs: Any) -> Any:
    """``gym.make(env_id, **kwargs)`` in a SubprocVecEnv worker (infeasible-action warnings off)."""
    import gymnasium as gym

    import bot_env  # noqa: F401

    warnings.filterwarnings("ignore", message=INFEASIBLE_WARNING, category=RuntimeWarning)
    return gym.make(env_id, **kwargs)


def training_vec_env(env_id: str, seed: int, settings: RunSettings, kwargs: dict) -> Any:
    """The training VecEnv: BOTEnvs in SB3's DummyVecEnv or SubprocVecEnv, or the native one.

    Either way env ``i`` starts from seed ``seed + i`` (SB3's convention). The native one
    (:class:`~agents.rl.vec_adapter.SB3VecEnv` in a VecMonitor) steps the same episodes as
    arrays, many times faster.
    """
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    if settings.vec == "dummy":
        return make_vec_env(
            env_id, n_envs=settings.n_envs, seed=seed, vec_env_cls=DummyVecEnv, env_kwargs=kwargs
        )
    if settings.vec == "subproc":
        return make_vec_env(
            functools.partial(make_bot_env, env_id),
            n_envs=settings.n_envs,
            seed=seed,
            vec_env_cls=SubprocVecEnv,
            env_kwargs=kwargs,
        )
    from agents.rl.vec_adapter import SB3VecEnv
    from bot_env.envs.vector_env import BOTVectorEnv
    from bot_env.registration import ALL_SCENARIO_IDS

    native = BOTVectorEnv(ALL_SCENARIO_IDS[env_id], num_envs=settings.n_envs, **kwargs)
    venv = VecMonitor(SB3VecEnv(native, info_keys=()))
    venv.seed(seed)
    return venv


def normalized_training_env(
    env_id: str, seed: int, settings: RunSettings, kwargs: dict, gamma: float
) -> Any:
    """:func:`training_vec_env`, in a training ``VecNormalize`` if ``settings.normalize``."""
    from stable_baselines3.common.vec_env import VecNormalize

    venv = training_vec_env(env_id, seed, settings, kwargs)
    if not settings.normalize:
        return venv
    options = {"norm_obs": True, "norm_reward": True, **settings.normalize_kwargs}
    return VecNormalize(venv, gamma=gamma, **options)


def evaluation_env(env_id: str, seed: int, settings: RunSettings, kwargs: dict) -> Any:
    """The held-out evaluation VecEnv: one BOTEnv, seeded ``EVAL_SEED_OFFSET + seed``.

    Wrapped like the training env (SB3's normalization sync walks both wrapper chains
    together), its VecNormalize neither updating nor normalizing rewards.
    """
    import gymnasium as gym
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor, VecNormalize

    eval_env: Any
    if settings.vec == "native":
        eval_env = VecMonitor(DummyVecEnv([lambda: gym.make(env_id, **kwargs)]))
        eval_env.seed(seed + EVAL_SEED_OFFSET)
    else:
        eval_env = make_vec_env(
            env_id,
            n_envs=1,
            seed=seed + EVAL_SEED_OFFSET,
            vec_env_cls=DummyVecEnv,
            env_kwargs=kwargs,
        )
    if settings.normalize:
        options = {"norm_obs": True, **settings.normalize_kwargs, "norm_reward": False}
        eval_env = VecNormalize(eval_env, training=False, **options)
    return eval_env
