"""The best open-loop plan against sampled target futures: a lattice DP of expected costs.

For a carrier at ``position`` at time index ``t0`` and S joint target trajectories sampled from
the carrier's belief, the open-loop problem

    min over a_0 .. a_{H-1} of (1/S) sum_s sum_{k=1..H} c(p_k, w^s_k)

(``p_k`` the carrier's position after k moves) is a *deterministic* DP on the carrier lattice
(why, and its three uses: docs/method.md, "The whole mission"): the DP of
:mod:`agents.planning.dp` with the sample-mean stage cost ``(1/S) sum_s c(m, w^s_k)`` and one
"grid point" of probability 1. With S = 1 and the target's mean (or true) path it is the exact
DP of CE-MPC (and the oracle).

:func:`solve_per_sample` is the other extreme: one deterministic DP per sampled future, whose
values averaged over the futures are the QMDP-like value of ``terminal: qmdp``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agents.planning.dp import DPSolution, action_shifts, solve_lattice_dp
from agents.planning.lattice_mdp import PlanningWindow, cost_matrix, make_window, target_positions
from bot_env.mission import Mission

# sampled futures of olfc, of the open-loop terminal value and of the open_loop baseline: 256
# measured closer to the oracle than 64 in scenarios 3-4 (`benchmarks/planner.py --part
# terminal`) at about 4x the replan time
TERMINAL_SAMPLES = 256


@dataclass(frozen=True)
class OpenLoopSolution:
    """The open-loop DP of a window: its lattice and its solution (one grid point).

    ``solution.values[k]``, shape ``B_k + (1,)``, is the expected cost-to-go (dB, summed over
    the remaining steps) of the best open-loop plan from each point of box k.
    """

    window: PlanningWindow
    solution: DPSolution

    @property
    def horizon(self) -> int:
        """Steps H of the plan."""
        return self.window.horizon

    def plan(self) -> list[int]:
        """The best action sequence from the start (ends early, with -1, at a dead end)."""
        shifts = action_shifts(self.window.half_width)
        n = np.zeros(3, dtype=int)
        out = []
        for k in range(self.horizon):
            a = self.solution.action(k, (int(n[0]), int(n[1]), int(n[2])), 0)
            out.append(a)
            if a < 0:
                break
            n = n + shifts[a]
        return out

    def values(self, k: int) -> np.ndarray:
        """``V_k`` over box k, shape ``B_k`` (inf where no feasible plan goes on)."""
        return self.solution.values[k][..., 0]

    @property
    def expected_cost(self) -> float:
        """Expected total cost (dB summed over the H steps) of the best plan from the start."""
        return float(self.solution.value(0, (0, 0, 0), 0))


def stage_costs(
    mission: Mission, window: PlanningWindow, samples: np.ndarray, mean: bool
) -> list[np.ndarray]:
    """Stage costs (dB) of boxes 1..H: ``B_k + (1,)`` (the mean over futures) or ``B_k + (S,)``.

    Costs are evaluated only at feasible lattice points (the DP ignores the others, left at 0):
    in 3-D control most of a box lies above the surface or below the deepest allowed depth.

    Parameters
    ----------
    samples : np.ndarray, shape (S, H + 1, 4 K)
        Joint target trajectories; column k is the state at window step k.
    mean : bool
        Average over the futures (the open-loop problem) or keep them apart (per sample).
    """
    n = 1 if mean else samples.shape[0]
    out = []
    for k in range(1, window.horizon + 1):
        feasible = window.feasible[k]
        costs = np.zeros((feasible.size, n))
        flat = feasible.reshape(-1)
        if flat.any():
            positions = window.positions[k][flat]
            if mean:  # the same floats as cost_matrix(...).mean(axis=1), without the matrix
                xy = target_positions(samples[:, k], mission.n_targets)
                costs[flat] = mission.world.pair_cost_means(positions, xy)
            else:
                costs[flat] = cost_matrix(mission, positions, samples[:, k])
        out.append(costs.reshape((*feasible.shape, n)))
    return out


def solve_open_loop(
    mission: Mission, position: np.ndarray, t0: int, samples: np.ndarray
) -> OpenLoopSolution:
    """The best open-loop plan from ``position`` at time index ``t0``.

    Parameters
    ----------
    mission : Mission
        The scenario's model (lattice, limits, nominal course, TL fields, cost).
    position : np.ndarray, shape (3,)
        Carrier position now (m).
    t0 : int
        Time index now.
    samples : np.ndarray, shape (S, H + 1, 4 K)
        Joint target trajectories over the H steps from now (column 0 is now); S = 1 with a
        single known path gives the exact deterministic DP.
    """
    return _solve(mission, position, t0, samples, mean=True)


def solve_per_sample(
    mission: Mission, position: np.ndarray, t0: int, samples: np.ndarray
) -> OpenLoopSolution:
    """One deterministic DP per sampled future, solved at once (S columns, no transitions).

    ``solution.values[k][..., s]`` is the clairvoyant cost-to-go from each point of box k if
    future ``s`` were the truth. Costs S times the work of :func:`solve_open_loop`.
    """
    return _solve(mission, position, t0, samples, mean=False)


def _solve(
    mission: Mission, position: np.ndarray, t0: int, samples: np.ndarray, mean: bool
) -> OpenLoopSolution:
    horizon = samples.shape[1] - 1
    window = make_window(mission, position, t0, horizon)
    costs = stage_costs(mission, window, samples, mean)
    identity = [np.eye(1 if mean else samples.shape[0])] * horizon
    solution = solve_lattice_dp(costs, identity, window.half_width, feasible=window.feasible[1:])
    return OpenLoopSolution(window, solution)
