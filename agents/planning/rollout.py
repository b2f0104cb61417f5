"""Rollout: one step of lookahead on top of a base policy's simulated cost-to-go.

Bertsekas' rollout (*Rollout, Policy Iteration, and Distributed Reinforcement Learning*, 2020,
ch. 2): at each decision, for every feasible move ``a``,

    Q(a) = (1/S) sum_s [ c(p_1(a), w^s_1) + sum_{k=2..T} c(p_k(a), w^s_k) ]

where ``w^s`` are S joint target futures sampled from the present belief, ``p_1(a)`` the
carrier's position after ``a`` and ``p_2(a) .. p_T(a)`` the positions the *base policy* would
take from there to the mission's end; the move with the least Q is applied, and everything is
done again at the next step from the updated belief. When Q is the base policy's exact
expected cost-to-go, rollout is never worse than its base (the policy-improvement property);
with S sampled futures it is so up to Monte Carlo error, which the tests check as a paired
statistical fact.

The base policies here decide from the present belief and then move open loop, so their
cost-to-go needs no simulated measurements:

``best_fixed_depth``
    From ``p_1``: the lattice depth with the least mean cost over the rest of the mission on
    the nominal course (scored on the same futures), reached as fast as the lattice allows,
    no horizontal moves - the rule of :class:`~agents.baselines.BestFixedDepth`.
``ce``
    From ``p_1``: the certainty-equivalent plan, the exact DP against the belief's mean path
    (the plan :class:`~agents.baselines.CertaintyEquivalentMPC` would commit to there). One DP
    from the present position gives it for every ``p_1``: its policy on box 1 onward.
``open_loop``
    From ``p_1``: the best open-loop plan against the futures (:mod:`agents.planning.open_loop`);
    rollout over it is open-loop feedback control, here with futures for the plan and for the
    score drawn separately.
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np
from typing_extensions import override

from agents.base import Agent, Info, belief
from agents.baselines import mean_path
from agents.planning.dp import action_shifts
from agents.planning.lattice_mdp import PlanningWindow, cost_matrix, sample_trajectories
from agents.planning.open_loop import OpenLoopSolution, solve_open_loop
from bot_env.mission import Mission
from bot_env.validation import as_choice, as_int

BASES = ("best_fixed_depth", "ce", "open_loop")


def follow_policy(sol: OpenLoopSolution, first: np.ndarray) -> np.ndarray:
    """Positions (A, H, 3) of the DP policy of ``sol`` started by each of the moves ``first``.

    Step 1 is the move itself (box 1, index ``shift[a]``); steps 2..H follow the DP's policy
    (its best action from each point, which is the best plan from there: principle of
    optimality). A dead end (-1) holds the nominal course (zero move) from there on.
    """
    window: PlanningWindow = sol.window
    hw = window.half_width
    shifts = action_shifts(hw)
    zero = len(shifts) // 2
    h = window.horizon
    out = np.empty((len(first), h, 3))
    for i, a in enumerate(first):
        n = shifts[a].copy()
        for k in range(1, h + 1):
            out[i, k - 1] = window.start + window.nominal[k] + n * window.step
            if k < h:
                nxt = sol.solution.action(k, (int(n[0]), int(n[1]), int(n[2])), 0)
                n = n + shifts[nxt if nxt >= 0 else zero]
    return out


def fixed_depth_paths(
    mission: Mission, info: Info, first: np.ndarray, futures: np.ndarray
) -> np.ndarray:
    """Positions (A, T, 3) of best-fixed-depth from the position after each move of ``first``.

    The depth is chosen from the carrier's depths reachable on the lattice (as
    :class:`~agents.baselines.BestFixedDepth` does) by its mean cost over steps 2..T on the
    nominal course against ``futures``; the carrier then changes depth by the largest lattice
    step toward it each step, with no horizontal move.
    """
    lat, lim = mission.lattice, mission.limits
    t0, steps = int(info["time_index"]), futures.shape[1] - 1
    nominal = mission.nominal_offsets(t0, steps)  # (T + 1, 3)
    p1 = info["carrier_position"] + nominal[1] + lat.offsets[first]  # (A, 3)
    dz = lat.step[2] or 25.0
    max_dz = lat.step[2] * lat.half_width[2]
    out = np.empty((len(first), steps, 3))
    out[:, 0] = p1
    for i, p in enumerate(p1):
        depths = p[2] + dz * np.arange(-200, 201)
        depths = depths[(depths >= lim.min_depth) & (depths <= lim.max_depth)]
        track = p + (nominal[2:] - nominal[1])  # (T - 1, 3): held course from p_1
        scores = np.zeros(depths.size)
        for k in range(steps - 1):
            pos = np.repeat(track[k][None, :], depths.size, axis=0)
            pos[:, 2] = depths
            scores += cost_matrix(mission, pos, futures[:, k + 2]).mean(axis=1)
        target = depths[np.argmin(scores)] if depths.size else p[2]
        z = p[2]
        for k in range(steps - 1):
            z = z + float(np.clip(target - z, -max_dz, max_dz))
            out[i, k + 1] = (track[k][0], track[k][1], z)
    return out


def path_costs(mission: Mission, paths: np.ndarray, futures: np.ndarray) -> np.ndarray:
    """Mean over futures of each path's total cost.

    Returns shape (A,) from paths (A, T, 3) and futures (S, T + 1, 4 K).
    """
    total = np.zeros(paths.shape[0])
    for k in range(paths.shape[1]):
        total += cost_matrix(mission, paths[:, k], futures[:, k + 1]).mean(axis=1)
    return total


class RolloutPlanner(Agent):
    """Rollout over a base policy (see the module docstring).

    Parameters
    ----------
    env : gym.Env or Mission
        The env it acts in, or its mission.
    seed : int
        Seed of its sampled futures.
    base : str
        ``"best_fixed_depth"``, ``"ce"`` or ``"open_loop"``.
    n_samples : int
        Sampled futures S that score the moves (and, for ``open_loop``, as many again that
        make the plans).
    """

    name = "rollout"

    def __init__(
        self,
        env: gym.Env | Mission,
        seed: int = 0,
        base: str = "ce",
        n_samples: int = 32,
    ) -> None:
        super().__init__(env, seed)
        self.base = as_choice(base, "rollout.base", BASES)
        self.n_samples = as_int(n_samples, "rollout.n_samples", ge=1)
        self.name = f"rollout({self.base})"
        self.forecasts: list[float] = []

    @override
    def act(self, observation: np.ndarray, info: Info) -> int:
        t_start = time.perf_counter()
        mission = self.mission
        actions = self.feasible_actions(info)
        steps = int(info["steps_remaining"])
        mean, cov, _ = belief(info)
        futures = sample_trajectories(mission, mean, cov, steps, self.n_samples, self.rng)
        paths = self._base_paths(info, actions, futures, mean, cov)
        q = path_costs(mission, paths, futures)
        best = int(np.argmin(q))
        self.forecasts.append(float(q[best]) / steps)
        self.replan_times.append(time.perf_counter() - t_start)
        return int(actions[best])

    def _base_paths(
        self,
        info: Info,
        actions: np.ndarray,
        futures: np.ndarray,
        mean: np.ndarray,
        cov: np.ndarray,
    ) -> np.ndarray:
        mission, position, t0 = self.mission, info["carrier_position"], int(info["time_index"])
        steps = futures.shape[1] - 1
        if self.base == "best_fixed_depth":
            return fixed_depth_paths(mission, info, actions, futures)
        if self.base == "ce":
            path = mean_path(mission, mean, steps)
            sol = solve_open_loop(mission, position, t0, path[None])
        else:  # open_loop: plans from other futures than the ones that score them
            plan_futures = sample_trajectories(mission, mean, cov, steps, self.n_samples, self.rng)
            sol = solve_open_loop(mission, position, t0, plan_futures)
        return follow_policy(sol, actions)
