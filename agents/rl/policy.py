"""A trained stable-baselines3 model as an agent (``--agent ALGO:PATH``).

The model decides from the observation, normalized with its run's saved ``VecNormalize``
statistics (``normalize_obs``); MaskablePPO also gets the step's feasible moves. It is checked
against the env first (:mod:`agents.rl.model_loading`; loading a model runs code).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from typing_extensions import override

from agents.base import Agent, Info
from agents.rl.algorithms import check_algo
from agents.rl.model_loading import load_model
from bot_env.envs.decision_view import OBSERVATION_KEY
from bot_env.mission import Mission
from bot_env.sim.features import PlannerFeatures, feature_bounds, make_features
from bot_env.sim.observation import observation_space
from bot_env.validation import fail

__all__ = ["RLAgent"]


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
        The model file, with its VecNormalize statistics beside it
        (:func:`~agents.rl.model_loading.statistics_file`).
    algo : str
        The algorithm (``ppo``, ``dqn``, ...).
    seed : int
        Unused by a deterministic policy; kept for the common agent signature.
    normalize : bool
        Normalize observations with the model's VecNormalize statistics (default); False:
        raw observations (``bot eval --no-normalize``).

    Attributes
    ----------
    run_record : RunRecord or None
        What the model was trained on (None: no run record, see
        :func:`~agents.rl.run_records.model_run_record`).
    observation_features : str or None
        The features the agent appends to the env's observation (None: none).
    features : PlannerFeatures or None
        What computes the :attr:`observation_features` the agent appends (None: none).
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

        Bound to its env, the agent decides from that env's present decision view, as every
        agent does. Unbound (built from a Mission), it decides from the ``observation`` given;
        MaskablePPO then needs ``action_masks``, and a planner-features model must be bound.
        """
        obs = self._start_prediction(observation, episode_start)
        batched = obs.ndim == 2
        row = obs[0] if batched else obs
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
                given = "a MaskablePPO agent with no env and no action_masks"
                allowed = "action_masks=..., or an agent bound to its env (make_agent(spec, env))"
                raise fail("predict", given, allowed)
        action = self.decide(row, info)
        return (np.array([action]), state) if batched else (action, state)

    def model_observation(self, observation: np.ndarray, info: Info) -> np.ndarray:
        """The observation the model was trained on, for the env's ``observation``.

        A default observation (float32 (obs_dim,)) for a planner-features model gets the
        features appended (float32 (obs_dim + n_actions,)) as ``BOTEnv`` computes, casts and
        clips them, bit for bit; any other observation is already the model's.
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
