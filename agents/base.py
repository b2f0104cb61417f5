"""The interface of everything that decides in a BOTEnv, and the two simplest agents.

An agent is built from the :class:`~bot_env.mission.Mission` (the scenario's static model) and
decides from ``act(observation, info)``, ``info`` the step's *decision view*
(:func:`bot_env.envs.decision_view.decision_view`: nothing computed from the truth); only
``privileged`` agents (the oracle) keep the env, for ``env.privileged()``. ``predict`` is
stable-baselines3's policy signature, reading the bound env's views (docs/method.md).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import VectorEnv
from typing_extensions import override

from bot_env.envs.bot_env import BOTEnv
from bot_env.envs.decision_view import OBSERVATION_KEY, DecisionView, decision_view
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


ENV_KINDS = (
    "a bot_env env (wrappers allowed), a gymnasium vector env of them (BOTVectorEnv, "
    "SyncVectorEnv), an SB3 VecEnv of them (DummyVecEnv, SubprocVecEnv, VecNormalize), or a "
    "bot_env Mission"
)


def _is_sb3_vec_env(env: Any) -> bool:
    """Duck-typed: SB3's VecEnv and its wrappers (SB3 is an optional dependency)."""
    return callable(getattr(env, "env_method", None)) and callable(getattr(env, "get_attr", None))


def as_mission(env_or_mission: Any) -> Mission:
    """The mission of an env (wrappers allowed), of a vector env, or the mission itself."""
    if isinstance(env_or_mission, Mission):
        return env_or_mission
    if isinstance(env_or_mission, gym.Env):
        return unwrap(env_or_mission).mission
    if isinstance(env_or_mission, VectorEnv):  # BOTVectorEnv, SyncVectorEnv, AsyncVectorEnv
        vector: Any = env_or_mission
        return vector.get_attr("mission")[0]
    if _is_sb3_vec_env(env_or_mission):
        return env_or_mission.get_attr("mission", indices=[0])[0]
    raise fail("env", type(env_or_mission).__name__, ENV_KINDS)


def decision_views(env: Any) -> list[DecisionView]:
    """Env i's decision view of its latest reset or step (with its raw observation), for each i.

    Parameters
    ----------
    env : gym.Env, gymnasium VectorEnv or SB3 VecEnv
        A BOTEnv under any wrappers (``get_wrapper_attr("decision_view")``), a gymnasium vector
        env of them (``call("decision_view")``) or an SB3 VecEnv of them
        (``env_method("decision_view")``: DummyVecEnv, SubprocVecEnv, VecNormalize, SB3VecEnv).
    """
    if isinstance(env, gym.Env):
        return [env.get_wrapper_attr("decision_view")()]
    if isinstance(env, VectorEnv):  # BOTVectorEnv, SyncVectorEnv, AsyncVectorEnv
        vector: Any = env
        return list(vector.call("decision_view"))
    if _is_sb3_vec_env(env):
        return list(env.env_method("decision_view"))
    raise fail("env", type(env).__name__, ENV_KINDS.replace(", or a bot_env Mission", ""))


def belief(info: Info) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The carrier's belief from a decision view: mean (K, 4), covariance (K, 4, 4), known (K,).

    The known state with zero covariance in scenarios 1-2; the TMA posterior in 3-4.
    """
    return info["belief_mean"], info["belief_cov"], info["belief_known"]


class Agent:
    """Base class: subclasses implement :meth:`act` (and :meth:`reset` if they plan).

    Parameters
    ----------
    env : env or Mission
        The env the agent will act in (wrappers allowed; a vector env of one env for
        :meth:`predict`), or its mission. The agent keeps the mission and, for
        :meth:`predict`, the env to read each decision's view from (:meth:`bind`).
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

    def __init__(self, env: Any, seed: int = 0) -> None:
        self.mission = as_mission(env)
        self._views_from = None if isinstance(env, Mission) else env  # where predict reads views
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

        A raw step ``info`` is reduced to its decision view here, so an agent never sees the
        scoring keys whatever loop calls it.
        """
        t0 = time.perf_counter()
        if not isinstance(info, DecisionView):
            info = decision_view(info)
        if not self._episode_started:
            self.reset(observation, info)
        action = int(self.act(observation, info))
        self.decision_times.append(time.perf_counter() - t0)
        return action

    def end_episode(self) -> None:
        """Mark the episode as over: the next decision starts a new one."""
        self._episode_started = False

    def bind(self, env: Any) -> Agent:
        """Read each decision's view from ``env`` in :meth:`predict` (returns the agent).

        ``env``: a BOTEnv under any wrappers, or a vector env of one (:func:`decision_views`).
        An agent built with an env is bound to it already.
        """
        name = as_mission(env).scenario.name
        if name != self.mission.scenario.name:
            allowed = f"an env of the agent's scenario {self.mission.scenario.name!r}"
            raise fail("env", f"an env of scenario {name!r}", allowed)
        self._views_from = env
        return self

    def present_view(self) -> DecisionView:
        """The decision view of the (one) env the agent is bound to (see :meth:`bind`)."""
        if self._views_from is None:
            raise fail(
                "predict",
                "an agent built from a Mission, with no env to read its decision view from",
                "an agent built with the env it acts in (make_agent(spec, env)), or "
                "agent.bind(env) first; or call agent.decide(observation, info)",
            )
        views = decision_views(self._views_from)
        if len(views) != 1:
            allowed = "one env per agent: PerEnvAgents(agents, env) runs one agent per env"
            raise fail("predict", f"an agent bound to {len(views)} envs", allowed)
        return views[0]

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray | int, Any]:
        """stable-baselines3's policy interface, for the env the agent is bound to.

        The agent decides from the env's present decision view and its raw observation: the
        ``observation`` given (one, or a batch of one; perhaps normalized) only fixes the
        batch shape. An ``episode_start`` of True starts a new episode.
        """
        batched = self._start_prediction(observation, episode_start).ndim == 2
        view = self.present_view()
        action = self.decide(view[OBSERVATION_KEY], view)
        return (np.array([action]), state) if batched else (action, state)

    def _start_prediction(
        self, observation: np.ndarray, episode_start: np.ndarray | None
    ) -> np.ndarray:
        """:meth:`predict`'s observation (one, or a batch of one); True ``episode_start``: new."""
        obs = np.asarray(observation)
        if obs.ndim == 2 and obs.shape[0] != 1:
            allowed = "one observation per call (PerEnvAgents runs one agent per env)"
            raise fail("observation", f"a batch of {obs.shape[0]}", allowed)
        if episode_start is not None and bool(np.any(episode_start)):
            self._episode_started = False
        return obs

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


class PerEnvAgents:
    """One agent per env of a vector env, behind stable-baselines3's ``predict``.

    ``evaluate_policy(PerEnvAgents([make_agent(spec, venv, seed + i) for i in range(n)],
    venv), venv)``: agent i decides for env i from env i's decision view.

    Parameters
    ----------
    agents : sequence of Agent
        One per env of ``env``, in env order.
    env : vector env
        A gymnasium vector env or an SB3 VecEnv of ``len(agents)`` bot_env envs.
    """

    def __init__(self, agents: Sequence[Agent], env: Any) -> None:
        self.agents = list(agents)
        self.env = env
        n = 1 if isinstance(env, gym.Env) else int(env.num_envs)
        if n != len(self.agents):
            raise fail("agents", f"{len(self.agents)} agents", f"one per env: {n}")

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Each agent's action (int64 (n,)) from its env's present decision view."""
        views = decision_views(self.env)
        starts = np.zeros(len(views), dtype=bool) if episode_start is None else episode_start
        actions = np.empty(len(views), dtype=np.int64)
        for i, (agent, view) in enumerate(zip(self.agents, views, strict=True)):
            if bool(starts[i]):
                agent.end_episode()
            actions[i] = agent.decide(view[OBSERVATION_KEY], view)
        return actions, state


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
