"""Rollout: one step of lookahead on top of a base policy's simulated cost-to-go.

Bertsekas' rollout (*Rollout, Policy Iteration, and Distributed Reinforcement Learning*, 2020,
ch. 2): at each decision, for every feasible move ``a``,

    Q(a) = (1/S) sum_s [ c(p_1(a), w^s_1) + sum_{k=2..T} c(p_k(a), w^s_k) ]

where ``w^s`` are S joint target futures sampled from the present belief, ``p_1(a)`` the
carrier's position after ``a`` and ``p_2(a) .. p_T(a)`` the positions the *base policy* would
take from there to the mission's end; the move with the least Q is applied. The bases
(docs/method.md, "Rollout"): ``best_fixed_depth``, ``ce``, ``open_loop`` (against futures
drawn apart from the scoring ones) and ``rl`` (:mod:`agents.planning.policy_rollout`).
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np
from typing_extensions import override

from agents.base import Agent, Info, belief
from agents.planning.belief_paths import best_fixed_depth, mean_path
from agents.planning.dp import action_shifts
from agents.planning.lattice_mdp import PlanningWindow, cost_matrix, sample_trajectories
from agents.planning.open_loop import OpenLoopSolution, solve_open_loop
from agents.planning.policy_rollout import (
    ROLLOUT_ALGOS,
    LearnedPolicy,
    PolicyBranches,
    parse_model_spec,
    sample_futures,
)
from bot_env.mission import Mission
from bot_env.sim import BranchState, prefix_positions
from bot_env.validation import as_choice, as_float, as_int, fail

BASES = ("best_fixed_depth", "ce", "open_loop", "rl")


def follow_policy(sol: OpenLoopSolution, first: np.ndarray) -> np.ndarray:
    """Positions (A, H, 3) of the DP policy of ``sol`` started by each of the moves ``first``.

    Steps 2..H follow the DP's policy (the best plan from there: principle of optimality); a
    dead end (-1) holds the nominal course (zero move) from there on.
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

    The depth of :func:`best_fixed_depth` over steps 2..T on the nominal course against
    ``futures``, approached by the largest lattice step each step, with no horizontal move.
    """
    lat = mission.lattice
    t0, steps = int(info["time_index"]), futures.shape[1] - 1
    nominal = mission.nominal_offsets(t0, steps)  # (T + 1, 3)
    p1 = info["carrier_position"] + nominal[1] + lat.offsets[first]  # (A, 3)
    max_dz = lat.step[2] * lat.half_width[2]
    out = np.empty((len(first), steps, 3))
    out[:, 0] = p1
    for i, p in enumerate(p1):
        track = p + (nominal[2:] - nominal[1])  # (T - 1, 3): held course from p_1
        target = best_fixed_depth(mission, p[2], track, futures[:, 2:])
        target = p[2] if target is None else target
        z = p[2]
        for k in range(steps - 1):
            z = z + float(np.clip(target - z, -max_dz, max_dz))
            out[i, k + 1] = (track[k][0], track[k][1], z)
    return out


def path_costs(mission: Mission, paths: np.ndarray, futures: np.ndarray) -> np.ndarray:
    """Mean over futures (S, T + 1, 4 K) of each path's total cost: (A,) for paths (A, T, 3)."""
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
        ``"best_fixed_depth"``, ``"ce"``, ``"open_loop"``, ``"rl"`` (with ``model``) or
        ``"ALGO:PATH"`` (the same as ``base="rl", model="ALGO:PATH"``).
    n_samples : int
        Sampled futures S that score the moves (and, for ``open_loop``, as many again that
        make the plans).
    model : str or None
        The base policy of ``base="rl"``: ``"ALGO:PATH"`` of a trained model (ALGO in
        :data:`~agents.planning.policy_rollout.ROLLOUT_ALGOS`), checked as ``bot eval`` does.
    margin : float
        Base ``rl`` only: leave the base policy's own move only when the best move's paired
        advantage on the S futures exceeds ``margin`` standard errors (0: plain rollout).
    """

    name = "rollout"

    def __init__(
        self,
        env: gym.Env | Mission,
        seed: int = 0,
        base: str = "ce",
        n_samples: int = 32,
        model: str | None = None,
        margin: float = 0.0,
    ) -> None:
        super().__init__(env, seed)
        if isinstance(base, str) and ":" in base:  # base: ALGO:PATH
            if model is not None:
                raise fail("rollout.model", model, "no model when base is ALGO:PATH")
            base, model = "rl", base
        self.base = as_choice(base, "rollout.base", BASES)
        self.n_samples = as_int(n_samples, "rollout.n_samples", ge=1)
        self.margin = as_float(margin, "rollout.margin", ge=0.0)
        self.deviations = 0  # decisions (base rl) that left the base policy's own move
        self.name = f"rollout({self.base})"
        self.forecasts: list[float] = []
        self.branches: PolicyBranches | None = None
        if self.base == "rl":
            if model is None:
                allowed = f"'ALGO:PATH' of a trained model (ALGO in {list(ROLLOUT_ALGOS)})"
                raise fail("rollout.model", None, f"{allowed} with base rl")
            parse_model_spec(model, "rollout.model")
            self.branches = PolicyBranches(self.mission, LearnedPolicy(self.mission, model))
        elif model is not None:
            raise fail("rollout.model", model, f"no model with base {self.base!r} (only with rl)")
        if self.margin > 0.0 and self.base != "rl":
            raise fail("rollout.margin", margin, f"0 with base {self.base!r} (a margin needs rl)")
        self._last: tuple[int, np.ndarray] | None = None  # (time index, carrier position)

    @override
    def act(self, observation: np.ndarray, info: Info) -> int:
        t_start = time.perf_counter()
        mission = self.mission
        actions = self.feasible_actions(info)
        steps = int(info["steps_remaining"])
        if self.branches is not None:
            q, best = self._policy_choice(info, actions)
        else:
            mean, cov, _ = belief(info)
            futures = sample_trajectories(mission, mean, cov, steps, self.n_samples, self.rng)
            paths = self._base_paths(info, actions, futures, mean, cov)
            q = path_costs(mission, paths, futures)
            best = int(np.argmin(q))
        self.forecasts.append(float(q[best]) / steps)
        self.replan_times.append(time.perf_counter() - t_start)
        return int(actions[best])

    @override
    def reset(self, observation: np.ndarray, info: Info) -> None:
        super().reset(observation, info)
        self._last = None

    def previous_position(self, info: Info) -> np.ndarray:
        """The carrier's position one step before the present (m, (3,); at time 0 the present).

        The position of its previous decision; else the filtering-only prefix's
        (:func:`~bot_env.sim.branches.prefix_positions`) if the carrier is on it, else the
        present position less the nominal displacement.
        """
        t0, here = int(info["time_index"]), np.asarray(info["carrier_position"], dtype=float)
        if t0 == 0:
            return here.copy()
        if self._last is not None and self._last[0] == t0 - 1:
            return self._last[1].copy()
        prefix = prefix_positions(self.mission, t0)
        if np.array_equal(prefix[t0], here):
            return prefix[t0 - 1]
        return here - self.mission.nominal[t0 - 1]

    def _policy_choice(self, info: Info, actions: np.ndarray) -> tuple[np.ndarray, int]:
        """Mean total costs (A,) of the moves followed by the learned base, and the choice.

        The least mean cost, unless its paired advantage over the base's own move is less than
        ``margin`` standard errors (``deviations`` counts the decisions that leave it).
        """
        assert self.branches is not None
        k, s = self.mission.n_targets, self.n_samples
        state = BranchState.from_decision(info, self.previous_position(info))
        self._last = (state.time_index, state.carrier_position.copy())
        targets = sample_futures(self.mission, info, s, self.rng)
        h = targets.shape[1] - 1
        noise = self.rng.standard_normal((s, h, k, 2))
        draws = self.rng.random((s, h, k))
        costs, base = self.branches.costs(state, actions, targets, noise, draws)
        q = costs.mean(axis=1)
        best = int(np.argmin(q))
        own = self.nearest_feasible(base, info)  # the move the env would apply for the base
        j = int(np.searchsorted(actions, own))
        if self.margin > 0.0 and best != j:
            d = costs[best] - costs[j]
            se = float(d.std(ddof=1)) / np.sqrt(s) if s > 1 else np.inf
            if not float(d.mean()) < -self.margin * se:
                best = j
        self.deviations += int(best != j)
        return q, best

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
