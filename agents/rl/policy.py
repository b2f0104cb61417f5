"""A trained stable-baselines3 model as an agent (``--agent ALGO:PATH``).

The model decides from the observation it is given, normalized with its run's saved
``VecNormalize`` statistics through SB3's own API (``VecNormalize.load`` and
``normalize_obs``); MaskablePPO also gets the step's feasible moves. Loading a model runs the
pickles in its ``.zip`` and ``vecnormalize.pkl``: load only models you trust.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from typing_extensions import override

from agents.base import Agent, Info
from agents.rl.algorithms import algo_class, check_algo
from bot_env.envs.bot_env import observation_space
from bot_env.mission import Mission
from bot_env.validation import ConfigError, fail


def stats_paths(model_path: Path) -> tuple[Path, Path]:
    """Where a model's VecNormalize statistics may be, in order.

    ``models/<algo>/<env>/<seed>.vecnormalize.pkl`` beside ``<seed>.zip``, or a ``bot train``
    run's ``vecnormalize.pkl``.
    """
    return (
        model_path.parent / f"{model_path.stem}.vecnormalize.pkl",
        model_path.parent / "vecnormalize.pkl",
    )


class _SpacesOnly(gym.Env):
    """An env with only spaces: what ``VecNormalize.load`` needs to check and attach to."""

    def __init__(self, observation_space: gym.Space, action_space: gym.Space) -> None:
        self.observation_space = observation_space
        self.action_space = action_space


@functools.lru_cache(maxsize=64)
def _load_policy(
    algo: str, path_str: str, stamps: tuple, n_targets: int, n_actions: int
) -> tuple[Any, Any]:
    """The SB3 model at ``path_str`` and its VecNormalize (or None).

    Loaded once per process, file version (``stamps``: mtime and size of the model and of its
    statistics files) and env shape (targets, actions): a deterministic policy holds no
    per-episode state, so every :class:`RLAgent` on the same files can share it.
    """
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    torch.set_num_threads(1)
    path = Path(path_str)
    cls = algo_class(algo)
    try:
        model = cls.load(str(path), device="cpu")
    except Exception as err:  # zip/pickle/torch errors all mean "not a model"
        raise ConfigError(
            f"model: {path} could not be loaded as a {algo} model ({type(err).__name__}: {err})"
        ) from None
    stats_path = next((q for q in stats_paths(path) if q.exists()), None)
    if stats_path is None:
        return model, None
    spaces = (observation_space(n_targets), gym.spaces.Discrete(n_actions))
    venv = DummyVecEnv([lambda: _SpacesOnly(*spaces)])
    normalizer = VecNormalize.load(str(stats_path), venv)
    normalizer.training = False
    return model, normalizer


class RLAgent(Agent):
    """A trained SB3 policy as an :class:`~agents.base.Agent` (the planners' evaluation path).

    Parameters
    ----------
    env : gym.Env or Mission
        The env to act in (its spaces must be the model's), or its mission.
    path : str or Path
        ``model.zip`` (or ``best_model.zip``) of a run, whose ``vecnormalize.pkl`` is read
        from the same folder, or ``models/<algo>/<env>/<seed>.zip`` with its
        ``<seed>.vecnormalize.pkl``.
    algo : str
        The algorithm (``ppo``, ``dqn``, ...).
    seed : int
        Unused by a deterministic policy; kept for the common agent signature.
    """

    def __init__(self, env: gym.Env | Mission, path: str | Path, algo: str, seed: int = 0) -> None:
        super().__init__(env, seed)
        algo = check_algo(algo)
        path = Path(path)
        if not path.exists():
            raise fail("model", str(path), "an existing model.zip from `bot train`")
        # cache key: the model's and its statistics' file versions
        stamps = tuple(
            (q.stat().st_mtime_ns, q.stat().st_size) if q.exists() else None
            for q in (path, *stats_paths(path))
        )
        self.model, self.normalizer = _load_policy(
            algo,
            str(path.resolve()),
            stamps,
            self.mission.n_targets,
            self.mission.lattice.n_actions,
        )
        self.algo = algo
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
        """SB3's interface, from the observation alone (MaskablePPO: plus the mask).

        Only MaskablePPO needs more than the observation: its mask comes from
        ``action_masks`` when given, else from the decision view of the env that returned the
        observation. PPO, DQN, A2C and RecurrentPPO work on any VecEnv, subprocesses included.
        """
        obs = np.asarray(observation)
        batched = obs.ndim == 2
        if batched and obs.shape[0] != 1:
            raise fail("observation", f"a batch of {obs.shape[0]}", "one observation per call")
        row = obs[0] if batched else obs
        if episode_start is not None and bool(np.any(episode_start)):
            self._episode_started = False
        info: dict[str, Any] = {}
        if self.algo == "maskable_ppo":
            mask = action_masks
            if mask is None:
                from bot_env.envs.decision_info import latest_decision_info

                mask = latest_decision_info(row)["action_mask"]
            info["action_mask"] = np.asarray(mask, dtype=bool).reshape(-1)
        action = self.decide(row, info)
        return (np.array([action]), state) if batched else (action, state)

    @override
    def act(self, observation: np.ndarray, info: Info) -> int:
        obs = np.asarray(observation)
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
