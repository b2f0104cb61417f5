"""What the present belief says about the next steps: mean paths, next positions, next costs.

Helpers shared by the planner, rollout and the classical baselines (:mod:`agents.baselines`);
they read the step's decision view and the mission's model only, never the true target state.
"""

from __future__ import annotations

import numpy as np

from agents.base import Info, belief
from agents.planning.lattice_mdp import cost_matrix, sample_trajectories
from agents.planning.open_loop import solve_open_loop
from bot_env.mission import Mission

__all__ = ["best_fixed_depth", "deterministic_plan", "expected_next_costs", "mean_path"]


def mean_path(mission: Mission, mean: np.ndarray, steps: int) -> np.ndarray:
    """The belief mean pushed through each target's motion model: (steps + 1, 4 K)."""
    return np.concatenate(
        [model.mean_path(mean[k], steps) for k, model in enumerate(mission.target_models)],
        axis=1,
    )


def deterministic_plan(
    mission: Mission, position: np.ndarray, t0: int, path: np.ndarray, horizon: int
) -> list[int]:
    """The exact DP's action sequence (-1 where no move is feasible) for a known target path.

    Parameters
    ----------
    mission : Mission
    position : np.ndarray, shape (3,)
        Carrier position now (m).
    t0 : int
        Time index now.
    path : np.ndarray, shape (horizon + 1, 4 K)
        Joint target states at window steps 0..horizon.
    horizon : int
        Steps H.
    """
    return solve_open_loop(mission, position, t0, path[None, : horizon + 1]).plan()


def expected_next_costs(
    mission: Mission, info: Info, actions: np.ndarray, n_samples: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Monte Carlo expected next-step cost of each action under the present belief.

    Returns
    -------
    expected : np.ndarray, shape (A,)
        Mean stage cost (dB) over ``n_samples`` draws of the next joint target state.
    draws : np.ndarray, shape (n_samples, 4 K)
        The draws (for a caller that adds a cost-to-go at them).
    """
    mean, cov, _ = belief(info)
    nxt = sample_trajectories(mission, mean, cov, 1, n_samples, rng)[:, 1]
    d = mission.nominal_displacement(info["time_index"])
    positions = info["carrier_position"] + d + mission.lattice.offsets[actions]  # (A, 3), m
    return cost_matrix(mission, positions, nxt).mean(axis=1), nxt


def best_fixed_depth(
    mission: Mission, z0: float, track: np.ndarray, futures: np.ndarray
) -> float | None:
    """The depth (m) with the least mean cost along ``track`` against ``futures``.

    The candidates are the lattice depths from ``z0`` within the depth limits; the carrier
    holds each along ``track`` (T, 3, its depth replaced), scored against the joint target
    states ``futures`` (S, T, 4 K) of the same steps. None if no depth is allowed.
    """
    lim = mission.limits
    depths = z0 + (mission.lattice.step[2] or 25.0) * np.arange(-200, 201)
    depths = depths[(depths >= lim.min_depth) & (depths <= lim.max_depth)]
    if not depths.size:
        return None
    scores = np.zeros(depths.size)
    for k in range(track.shape[0]):
        pos = np.repeat(track[k][None, :], depths.size, axis=0)
        pos[:, 2] = depths
        scores += cost_matrix(mission, pos, futures[:, k]).mean(axis=1)
    return float(depths[np.argmin(scores)])
