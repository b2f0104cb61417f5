"""Classical baselines: greedy, best fixed depth, certainty-equivalent MPC, clairvoyant oracle.

All decide from the carrier-side state of the bound env and its world model; only the
:class:`ClairvoyantOracle` reads the privileged future (and says so: ``privileged = True``).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from agents.base import Agent
from agents.dp import action_shifts, solve_lattice_dp
from agents.lattice_mdp import cost_matrix, make_window, sample_trajectories


def _mean_path(env, mean: np.ndarray, steps: int) -> np.ndarray:
    """The belief mean pushed through the motion model: (steps + 1, 4 K)."""
    path = np.empty((steps + 1, 4 * env.n_targets))
    for k, target in enumerate(env.scenario.targets):
        f = target.model.transition
        w = mean[k].copy()
        for t in range(steps + 1):
            path[t, 4 * k : 4 * k + 4] = w
            w = f @ w
    return path


def deterministic_plan(env, path: np.ndarray, horizon: int) -> list[int]:
    """The exact DP's action sequence for a known target path (the carrier lattice is exact).

    Parameters
    ----------
    path : np.ndarray, shape (horizon + 1, 4 K)
        Joint target states at window steps 0..horizon.

    Returns
    -------
    list of int
        The optimal action index of each step (-1 where no move is feasible).
    """
    window = make_window(env, horizon)
    costs = [
        cost_matrix(env, window.positions[k + 1], path[k + 1 : k + 2]).reshape(
            (*window.feasible[k + 1].shape, 1)
        )
        for k in range(horizon)
    ]
    one = [np.ones((1, 1))] * horizon
    sol = solve_lattice_dp(costs, one, window.half_width, feasible=window.feasible[1:])
    shifts = action_shifts(window.half_width)
    n = np.zeros(3, dtype=int)
    plan = []
    for k in range(horizon):
        a = sol.action(k, tuple(int(v) for v in n), 0)
        plan.append(a)
        if a < 0:
            break
        n = n + shifts[a]
    return plan


def nearest_feasible(agent: Agent, action: int) -> int:
    """``action`` if feasible now, else the feasible move nearest to it."""
    mask = agent.env.action_masks()
    if action >= 0 and mask[action]:
        return action
    offsets = agent.env.lattice.offsets
    ref = offsets[action] if action >= 0 else np.zeros(3)
    d = np.linalg.norm(offsets - ref, axis=1)
    d[~mask] = np.inf
    return int(np.argmin(d))


class Greedy(Agent):
    """One step ahead: the feasible move with the least expected next-step cost under the
    current belief (Monte Carlo over ``n_samples`` draws of the next target state)."""

    name = "greedy"

    def __init__(self, env: gym.Env, seed: int = 0, n_samples: int = 256) -> None:
        super().__init__(env, seed)
        self.n_samples = int(n_samples)

    def act(self) -> int:
        env = self.env
        mean, cov, _ = env.target_belief()
        nxt = sample_trajectories(env, mean, cov, 1, self.n_samples, self.rng)[:, 1]
        actions = self.feasible_actions()
        pos = env.carrier_position + env.nominal_displacement() + env.lattice.offsets[actions]
        expected = cost_matrix(env, pos, nxt).mean(axis=1)
        return int(actions[np.argmin(expected)])


class BestFixedDepth(Agent):
    """Dive to the depth that is best on average over the mission and hold it.

    At the episode's first decision, every lattice depth is scored by its mean cost over the
    remaining steps on the nominal course, averaged over ``n_samples`` target trajectories from
    the belief; then the carrier moves toward that depth as fast as the lattice allows, with no
    horizontal moves.
    """

    name = "best_fixed_depth"

    def __init__(self, env: gym.Env, seed: int = 0, n_samples: int = 64) -> None:
        super().__init__(env, seed)
        self.n_samples = int(n_samples)
        self.target_depth: float | None = None

    def reset(self) -> None:
        super().reset()
        env = self.env
        steps = env.steps_remaining
        mean, cov, _ = env.target_belief()
        traj = sample_trajectories(env, mean, cov, steps, self.n_samples, self.rng)
        dz = env.lattice.step[2] or 25.0
        lim = env.world.limits
        z0 = env.carrier_position[2]
        depths = z0 + dz * np.arange(-200, 201)
        depths = depths[(depths >= lim.min_depth) & (depths <= lim.max_depth)]
        start = env.carrier_position
        track = (
            np.cumsum(
                [env.nominal_displacement(env.current_time_index + k) for k in range(steps)], axis=0
            )
            + start
        )
        scores = np.zeros(depths.size)
        for k in range(steps):
            pos = np.repeat(track[k][None, :], depths.size, axis=0)
            pos[:, 2] = depths
            scores += cost_matrix(env, pos, traj[:, k + 1]).mean(axis=1)
        self.target_depth = float(depths[np.argmin(scores)])

    def act(self) -> int:
        env = self.env
        offsets = env.lattice.offsets
        actions = self.feasible_actions()
        horizontal = np.all(offsets[actions, :2] == 0.0, axis=1)
        candidates = actions[horizontal] if horizontal.any() else actions
        z_next = env.carrier_position[2] + offsets[candidates, 2]
        return int(candidates[np.argmin(np.abs(z_next - self.target_depth))])


def default_horizon(env, depth_only: int = 40, three_d: int = 10) -> int:
    """A replanning horizon that stays cheap: the 3-D lattice box grows as k^3."""
    hw = env.lattice.half_width
    return depth_only if hw[0] == 0 and hw[1] == 0 else three_d


class CertaintyEquivalentMPC(Agent):
    """Replan every step with the target on its mean path: the exact DP of a deterministic
    problem over the next ``max_horizon`` steps (default 40 for depth-only control, 10 in 3-D,
    never past the mission's end), applying its first move."""

    name = "ce_mpc"

    def __init__(self, env: gym.Env, seed: int = 0, max_horizon: int | None = None) -> None:
        super().__init__(env, seed)
        self.max_horizon = int(max_horizon or default_horizon(self.env))

    def act(self) -> int:
        env = self.env
        horizon = min(env.steps_remaining, self.max_horizon)
        mean, _, _ = env.target_belief()
        plan = deterministic_plan(env, _mean_path(env, mean, horizon), horizon)
        return nearest_feasible(self, plan[0])


class ClairvoyantOracle(Agent):
    """PRIVILEGED: the exact DP given the episode's true future target path.

    It reads ``env.privileged_target_trajectories()``, so it is not a causal policy: its cost
    is a lower bound for any agent with the same actions (the carrier's motion is
    deterministic, so the open-loop optimum is the optimum). It plans once per episode, over
    the whole remaining mission, and follows the plan.
    """

    name = "oracle"
    privileged = True

    def reset(self) -> None:
        super().reset()
        env = self.env
        horizon = env.steps_remaining
        t = env.current_time_index
        future = env.privileged_target_trajectories()[t : t + horizon + 1]
        self._plan = deterministic_plan(env, future.reshape(future.shape[0], -1), horizon)
        self._k = 0

    def act(self) -> int:
        a = self._plan[self._k] if self._k < len(self._plan) else -1
        self._k += 1
        return nearest_feasible(self, a)
