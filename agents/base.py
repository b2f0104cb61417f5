"""The interface of everything that decides in a BOTEnv.

An agent is bound to one env instance (the carrier's own computer): it reads the carrier-side
state the env exposes publicly (position, time, nominal course, action mask, the target belief
from :meth:`BOTEnv.target_belief`) and the shared world model (``env.world``: ocean, TL
fields, lattice, limits, cost). Only agents marked ``privileged`` (the clairvoyant oracle) may
call ``env.privileged_target_trajectories()``.

``predict`` follows stable-baselines3's policy signature, so ``evaluate_policy`` can score any
agent on a ``DummyVecEnv([lambda: env])`` wrapping its bound env.
"""

from __future__ import annotations

import time
from typing import Any

import gymnasium as gym
import numpy as np

from bot_env.envs.bot_env import BOTEnv

AGENT_STREAM = 0xA6E7  # extra entropy word: agent streams differ from the env's for one seed


def unwrap(env: gym.Env) -> BOTEnv:
    """The BOTEnv under any wrappers (raises TypeError for another env)."""
    base = env.unwrapped
    if not isinstance(base, BOTEnv):
        raise TypeError(f"env: got {type(base).__name__}; allowed: a bot_env BOTEnv")
    return base


class Agent:
    """Base class: subclasses implement :meth:`act` (and :meth:`reset` if they plan).

    Parameters
    ----------
    env : gym.Env
        The env the agent acts in (wrappers allowed).
    seed : int
        Seed of the agent's own randomness (sampling, random actions).

    Attributes
    ----------
    decision_times : list of float
        Wall time (s) of each decision, replanning included.
    replan_times : list of float
        Wall time (s) of each (re)plan, for agents that plan.
    """

    name = "agent"
    privileged = False

    def __init__(self, env: gym.Env, seed: int = 0) -> None:
        self.env = unwrap(env)
        self.seed = int(seed)
        # The agent's stream is derived from, not equal to, the episode seed: the env seeds
        # its own generator with the same integer, and equal streams would correlate the
        # agent's samples (random moves, sampled futures) with the true noise of the episode.
        self.rng = np.random.default_rng([AGENT_STREAM, self.seed])
        self.decision_times: list[float] = []
        self.replan_times: list[float] = []
        self._episode_started = False

    def reset(self) -> None:
        """Called at the start of each episode, after ``env.reset``."""
        self._episode_started = True

    def act(self) -> int:
        """The action index for the env's present state."""
        raise NotImplementedError

    def decide(self) -> int:
        """Time :meth:`act` (and the episode's first :meth:`reset` if it was not called)."""
        t0 = time.perf_counter()
        if not self._episode_started:
            self.reset()
        action = int(self.act())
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

        ``observation`` is only used for its shape (a batch of one from a VecEnv, or a single
        observation); the decision comes from the bound env. ``episode_start`` True starts a
        new episode.
        """
        if episode_start is not None and bool(np.any(episode_start)):
            self._episode_started = False
        action = self.decide()
        if np.ndim(observation) == 2:
            return np.array([action]), state
        return action, state

    # ------------------------------------------------------------ helpers
    def feasible_actions(self) -> np.ndarray:
        """Indices of the feasible actions now."""
        return np.flatnonzero(self.env.action_masks())


class NoControl(Agent):
    """Keeps the nominal course: the zero move (or the nearest feasible one)."""

    name = "no_control"

    def act(self) -> int:
        mask = self.env.action_masks()
        zero = self.env.lattice.zero_action
        if mask[zero]:
            return zero
        offsets = self.env.lattice.offsets
        d = np.linalg.norm(offsets, axis=1)
        d[~mask] = np.inf
        return int(np.argmin(d))


class RandomFeasible(Agent):
    """A uniformly random feasible move each step (seeded)."""

    name = "random"

    def act(self) -> int:
        return int(self.rng.choice(self.feasible_actions()))
