"""The interface of everything that decides in a BOTEnv, and the two simplest agents.

An agent is built from the :class:`~bot_env.mission.Mission` (the scenario's static model: TL
fields, lattice, limits, cost, nominal course, the targets' motion law) and decides from what
each step returns: ``act(observation, info)``, where ``info`` is the step's *decision view*
(:func:`bot_env.envs.decision_info.decision_view`: the carrier's position, the time, the
feasible moves, its belief about the targets; nothing computed from the truth). Only agents
marked ``privileged`` (the clairvoyant oracle) are given the env itself, for
``env.privileged()``.

``predict`` follows stable-baselines3's policy signature, so SB3's ``evaluate_policy`` scores
any agent on any in-process env of its scenario: it decides from the observation it is given,
with the decision view of the env that returned that observation
(:func:`bot_env.envs.decision_info.latest_decision_info`).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

import gymnasium as gym
import numpy as np
from typing_extensions import override

from bot_env.envs.bot_env import BOTEnv
from bot_env.envs.decision_info import decision_view, latest_decision_info
from bot_env.mission import Mission
from bot_env.validation import fail

AGENT_STREAM = 0xA6E7  # extra entropy word: agent streams differ from the env's for one seed

Info = Mapping[str, Any]


def unwrap(env: gym.Env) -> BOTEnv:
    """The BOTEnv under any wrappers (raises TypeError for another env)."""
    base = env.unwrapped
    if not isinstance(base, BOTEnv):
        raise TypeError(f"env: got {type(base).__name__}; allowed: a bot_env BOTEnv")
    return base


def as_mission(env_or_mission: gym.Env | Mission) -> Mission:
    """The mission of an env (wrappers allowed), or the mission itself."""
    if isinstance(env_or_mission, Mission):
        return env_or_mission
    if isinstance(env_or_mission, gym.Env):
        return unwrap(env_or_mission).mission
    raise fail("env", type(env_or_mission).__name__, "a bot_env env or a bot_env Mission")


def belief(info: Info) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The carrier's belief from a decision view: mean (K, 4), covariance (K, 4, 4), known (K,).

    The known state with zero covariance in scenarios 1-2; the TMA posterior in 3-4 (zeros
    and the identity where a target has no estimate yet).
    """
    return info["belief_mean"], info["belief_cov"], info["belief_known"]


class Agent:
    """Base class: subclasses implement :meth:`act` (and :meth:`reset` if they plan).

    Parameters
    ----------
    env : gym.Env or Mission
        The env the agent will act in (wrappers allowed), or its mission; only the mission
        (the scenario's static model) is kept.
    seed : int
        Seed of the agent's own randomness (sampling, random actions).

    Attributes
    ----------
    mission : Mission
    decision_times : list of float
        Wall time (s) of each decision, replanning included.
    replan_times : list of float
        Wall time (s) of each (re)plan, for agents that plan.
    """

    name = "agent"
    privileged = False

    def __init__(self, env: gym.Env | Mission, seed: int = 0) -> None:
        self.mission = as_mission(env)
        self.seed = int(seed)
        # The agent's stream is derived from, not equal to, the episode seed: the env seeds
        # its own generator with the same integer, and equal streams would correlate the
        # agent's samples (random moves, sampled futures) with the true noise of the episode.
        self.rng = np.random.default_rng([AGENT_STREAM, self.seed])
        self.decision_times: list[float] = []
        self.replan_times: list[float] = []
        self._episode_started = False

    def reset(self, observation: np.ndarray, info: Info) -> None:
        """Start an episode (called before its first decision, with that decision's input)."""
        self._episode_started = True

    def act(self, observation: np.ndarray, info: Info) -> int:
        """The action index for the present step, from its observation and decision view."""
        raise NotImplementedError

    def decide(self, observation: np.ndarray, info: Info) -> int:
        """Time :meth:`act` (and the episode's :meth:`reset` before its first decision).

        ``info`` may be the raw ``info`` of a step: it is reduced to its decision view here
        (:func:`~bot_env.envs.decision_info.decision_view`), so an agent never sees the
        scoring keys whatever loop calls it.
        """
        t0 = time.perf_counter()
        if not isinstance(info, MappingProxyType):
            info = decision_view(info)
        if not self._episode_started:
            self.reset(observation, info)
        action = int(self.act(observation, info))
        self.decision_times.append(time.perf_counter() - t0)
        return action

    def end_episode(self) -> None:
        """Mark the episode as over: the next decision starts a new one."""
        self._episode_started = False

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray | int, Any]:
        """stable-baselines3's policy interface.

        ``observation`` is one observation or a batch of one (from a one-env VecEnv); the
        agent decides from it and from the decision view of the env that returned it. An
        ``episode_start`` of True starts a new episode.
        """
        obs = np.asarray(observation)
        batched = obs.ndim == 2
        if batched and obs.shape[0] != 1:
            raise fail("observation", f"a batch of {obs.shape[0]}", "one observation per call")
        row = obs[0] if batched else obs
        if episode_start is not None and bool(np.any(episode_start)):
            self._episode_started = False
        action = self.decide(row, latest_decision_info(row))
        return (np.array([action]), state) if batched else (action, state)

    # ------------------------------------------------------------ helpers
    def feasible_actions(self, info: Info) -> np.ndarray:
        """Indices of the feasible actions of the present step."""
        return np.flatnonzero(info["action_mask"])

    def nearest_feasible(self, action: int | None, info: Info) -> int:
        """``action`` if feasible now, else the feasible move nearest to it (None: zero)."""
        applied = self.mission.lattice.nearest_feasible(action, info["action_mask"])
        if applied is None:  # no feasible move at all: the env will say so
            return self.mission.lattice.zero_action
        return applied


class NoControl(Agent):
    """Keeps the nominal course: the zero move (or the nearest feasible one)."""

    name = "no_control"

    @override
    def act(self, observation: np.ndarray, info: Info) -> int:
        return self.nearest_feasible(self.mission.lattice.zero_action, info)


class RandomFeasible(Agent):
    """A uniformly random feasible move each step (seeded)."""

    name = "random"

    @override
    def act(self, observation: np.ndarray, info: Info) -> int:
        return int(self.rng.choice(self.feasible_actions(info)))
