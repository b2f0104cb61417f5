"""Classical baselines: greedy, best fixed depth, certainty-equivalent MPC, clairvoyant oracle.

All decide from the step's decision view and the mission's model; only the
:class:`ClairvoyantOracle` reads the privileged future (``privileged = True``). The belief
helpers they share with the planner are in :mod:`agents.planning.belief_paths`.
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np
from typing_extensions import override

from agents.base import Agent, Info, belief, unwrap
from agents.planning.belief_paths import (
    best_fixed_depth,
    deterministic_plan,
    expected_next_costs,
    mean_path,
)
from agents.planning.lattice_mdp import sample_trajectories
from agents.planning.open_loop import TERMINAL_SAMPLES, solve_open_loop
from bot_env.mission import Mission
from bot_env.validation import as_int


class Greedy(Agent):
    """The feasible move with the least expected next-step cost (``n_samples`` draws)."""

    name = "greedy"

    def __init__(self, env: gym.Env | Mission, seed: int = 0, n_samples: int = 256) -> None:
        super().__init__(env, seed)
        self.n_samples = as_int(n_samples, "greedy.n_samples", ge=1)

    @override
    def act(self, observation: np.ndarray, info: Info) -> int:
        actions = self.feasible_actions(info)
        expected, _ = expected_next_costs(self.mission, info, actions, self.n_samples, self.rng)
        return int(actions[np.argmin(expected)])


class BestFixedDepth(Agent):
    """Dive to the depth that is best on average over the mission and hold it.

    At the episode's first decision, every lattice depth is scored by its mean cost over the
    remaining steps on the nominal course, averaged over ``n_samples`` target trajectories from
    the belief; then the carrier moves toward that depth as fast as the lattice allows, with no
    horizontal moves.
    """

    name = "best_fixed_depth"

    def __init__(self, env: gym.Env | Mission, seed: int = 0, n_samples: int = 64) -> None:
        super().__init__(env, seed)
        self.n_samples = as_int(n_samples, "best_fixed_depth.n_samples", ge=1)
        self.target_depth: float | None = None

    @override
    def reset(self, observation: np.ndarray, info: Info) -> None:
        super().reset(observation, info)
        mission = self.mission
        steps = int(info["steps_remaining"])
        mean, cov, _ = belief(info)
        traj = sample_trajectories(mission, mean, cov, steps, self.n_samples, self.rng)
        start = info["carrier_position"]
        track = start + mission.nominal_offsets(int(info["time_index"]), steps)[1:]
        self.target_depth = best_fixed_depth(mission, start[2], track, traj[:, 1:])

    @override
    def act(self, observation: np.ndarray, info: Info) -> int:
        offsets = self.mission.lattice.offsets
        actions = self.feasible_actions(info)
        horizontal = np.all(offsets[actions, :2] == 0.0, axis=1)
        candidates = actions[horizontal] if horizontal.any() else actions
        z_next = info["carrier_position"][2] + offsets[candidates, 2]
        return int(candidates[np.argmin(np.abs(z_next - self.target_depth))])


class CertaintyEquivalentMPC(Agent):
    """Certainty-equivalent MPC: replan every step with the target on its mean path.

    The exact DP of the deterministic problem over the next ``max_horizon`` steps (default 40
    for depth-only control, 10 in 3-D, never past the mission's end); its first move is applied.
    """

    name = "ce_mpc"

    def __init__(
        self, env: gym.Env | Mission, seed: int = 0, max_horizon: int | None = None
    ) -> None:
        super().__init__(env, seed)
        hw = self.mission.lattice.half_width
        cheap = 40 if hw[0] == 0 and hw[1] == 0 else 10  # the 3-D lattice box grows as k^3
        self.max_horizon = (
            cheap if max_horizon is None else as_int(max_horizon, "ce_mpc.max_horizon", ge=1)
        )

    @override
    def act(self, observation: np.ndarray, info: Info) -> int:
        horizon = min(int(info["steps_remaining"]), self.max_horizon)
        mean, _, _ = belief(info)
        path = mean_path(self.mission, mean, horizon)
        plan = deterministic_plan(
            self.mission, info["carrier_position"], int(info["time_index"]), path, horizon
        )
        return self.nearest_feasible(plan[0], info)


class _CommittedPlan(Agent):
    """Follows the plan :meth:`reset` makes at the episode's first decision (then the zero move)."""

    def __init__(self, env: gym.Env | Mission, seed: int = 0) -> None:
        super().__init__(env, seed)
        self._plan: list[int] = []
        self._k = 0

    @override
    def act(self, observation: np.ndarray, info: Info) -> int:
        a = self._plan[self._k] if self._k < len(self._plan) else -1
        self._k += 1
        return self.nearest_feasible(a, info)


class BestOpenLoop(_CommittedPlan):
    """The best open-loop plan, committed at the first decision and never revised.

    The move sequence that minimises the mean total cost of ``n_samples`` target trajectories
    drawn from the first belief (:func:`agents.planning.open_loop.solve_open_loop`), followed
    whatever the carrier hears: an agent that beats it shows a positive value of feedback.
    """

    name = "open_loop"

    def __init__(
        self, env: gym.Env | Mission, seed: int = 0, n_samples: int = TERMINAL_SAMPLES
    ) -> None:
        super().__init__(env, seed)
        self.n_samples = as_int(n_samples, "open_loop.n_samples", ge=1)
        self.forecasts: list[float] = []

    @override
    def reset(self, observation: np.ndarray, info: Info) -> None:
        super().reset(observation, info)
        t0 = time.perf_counter()
        steps = int(info["steps_remaining"])
        mean, cov, _ = belief(info)
        samples = sample_trajectories(self.mission, mean, cov, steps, self.n_samples, self.rng)
        sol = solve_open_loop(
            self.mission, info["carrier_position"], int(info["time_index"]), samples
        )
        self._plan = sol.plan()
        self._k = 0
        self.forecasts = [sol.expected_cost / steps]
        self.replan_times.append(time.perf_counter() - t0)


class ClairvoyantOracle(_CommittedPlan):
    """PRIVILEGED: the exact DP given the episode's true future target path.

    It reads ``env.privileged().target_trajectories()``: not a causal policy, its cost is a
    lower bound for any agent with the same actions (the carrier's motion is deterministic).
    It plans once per episode and follows the plan; it must be given the env, not a mission.
    ``planned_cost`` is the plan's mean stage cost (dB/step) over the controlled steps, as the
    DP values it (kept out of ``forecasts``, which the episode results report for forecasting
    agents; the oracle's forecast is exact, tests/agents/test_pinned_oracle.py).
    """

    name = "oracle"
    privileged = True

    def __init__(self, env: gym.Env, seed: int = 0) -> None:
        super().__init__(env, seed)
        self._env = unwrap(env)
        self.planned_cost = float("nan")

    @override
    def reset(self, observation: np.ndarray, info: Info) -> None:
        super().reset(observation, info)
        horizon = int(info["steps_remaining"])
        t = int(info["time_index"])
        future = self._env.privileged().target_trajectories()[t : t + horizon + 1]
        path = future.reshape(future.shape[0], -1)
        plan = solve_open_loop(self.mission, info["carrier_position"], t, path[None])
        self._plan = plan.plan()  # = deterministic_plan(..., path, horizon)
        self.planned_cost = plan.expected_cost / horizon
        self._k = 0
