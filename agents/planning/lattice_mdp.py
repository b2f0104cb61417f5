"""The finite MDP of a planning window, built from the mission the env itself runs on.

For a window of ``H`` steps starting now, the carrier's reachable lattice points at step k are
``s_now + D_k + n * step`` with ``D_k`` the nominal course displacement accumulated over the
window (:meth:`Mission.nominal_offsets`) and ``n`` in the index box of
:func:`agents.planning.dp.box_offsets`. Their feasibility and the stage costs come from
``mission.world`` (the same limits, TL fields and cost as the env), and the target's future
from its motion model, sampled from the carrier's belief (the step's ``info``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.planning.dp import box_offsets, box_shape
from bot_env.mission import Mission


@dataclass(frozen=True)
class PlanningWindow:
    """Carrier lattice of a planning window.

    Attributes
    ----------
    t0 : int
        Env time index at the start of the window.
    horizon : int
        Number of steps H.
    start : np.ndarray, shape (3,)
        Carrier position at the start (m).
    step : np.ndarray, shape (3,)
        Lattice spacing (m).
    half_width : tuple of 3 int
        Lattice control ranges L.
    nominal : np.ndarray, shape (H + 1, 3)
        Accumulated nominal displacement D_k (m), D_0 = 0.
    positions : list of np.ndarray
        For k = 0..H, the positions (m) of box k's points, shape (prod(B_k), 3), C order.
    feasible : list of np.ndarray
        For k = 0..H, bool arrays of shape B_k.
    """

    t0: int
    horizon: int
    start: np.ndarray
    step: np.ndarray
    half_width: tuple[int, int, int]
    nominal: np.ndarray
    positions: list[np.ndarray]
    feasible: list[np.ndarray]

    def lattice_index(self, k: int, position: np.ndarray) -> tuple[int, int, int]:
        """The box index n (relative to the start) of a position at window step k."""
        rel = np.asarray(position, dtype=float) - self.start - self.nominal[k]
        n = np.zeros(3, dtype=int)
        moving = self.step > 0
        n[moving] = np.rint(rel[moving] / self.step[moving]).astype(int)
        return int(n[0]), int(n[1]), int(n[2])


def make_window(mission: Mission, position: np.ndarray, t0: int, horizon: int) -> PlanningWindow:
    """The lattice of the ``horizon`` steps from ``position`` (m, (3,)) at time index ``t0``."""
    lattice = mission.lattice
    hw = lattice.half_width
    step = np.asarray(lattice.step, dtype=float)
    start = np.array(position, dtype=float)
    nominal = mission.nominal_offsets(t0, horizon)
    positions, feasible = [], []
    for k in range(horizon + 1):
        pos = start + nominal[k] + box_offsets(k, hw) * step
        positions.append(pos)
        feasible.append(mission.limits.feasible(pos).reshape(box_shape(k, hw)))
    return PlanningWindow(t0, horizon, start, step, hw, nominal, positions, feasible)


def sample_trajectories(
    mission: Mission,
    mean: np.ndarray,
    cov: np.ndarray,
    horizon: int,
    n: int,
    rng: np.random.Generator,
) -> np.ndarray:
    """Joint target trajectories from the belief ``N(mean, cov)`` through the motion model.

    Parameters
    ----------
    mean : np.ndarray, shape (K, 4)
    cov : np.ndarray, shape (K, 4, 4)
        Zero for a known state.
    horizon : int
        Steps H.
    n : int
        Number of trajectories.

    Returns
    -------
    np.ndarray, shape (n, H + 1, 4 K)
        Targets concatenated in order, each as (x, vx, y, vy).
    """
    out = np.empty((n, horizon + 1, 4 * mission.n_targets))
    for k, model in enumerate(mission.target_models):
        out[:, :, 4 * k : 4 * k + 4] = simulate_paths(model, mean[k], cov[k], n, horizon, rng)
    return out


def simulate_paths(
    model: Any, mean: np.ndarray, cov: np.ndarray, n: int, steps: int, rng: np.random.Generator
) -> np.ndarray:
    """``n`` paths (n, steps + 1, 4) of a target's motion ``model`` from ``N(mean, cov)``."""
    vals, vecs = np.linalg.eigh(0.5 * (cov + cov.T))
    root = vecs * np.sqrt(np.clip(vals, 0.0, None))
    w0 = mean + rng.standard_normal((n, 4)) @ root.T
    eps = rng.standard_normal((steps, n, 2))
    return model.simulate(w0, eps).transpose(1, 0, 2)


def target_positions(joint_states: np.ndarray, n_targets: int) -> np.ndarray:
    """Horizontal positions (..., K, 2) of joint states (..., 4 K)."""
    w = joint_states.reshape(*joint_states.shape[:-1], n_targets, 4)
    return w[..., [0, 2]]


def cost_matrix(mission: Mission, positions: np.ndarray, joint_states: np.ndarray) -> np.ndarray:
    """Stage cost (dB, (P, S)) of each carrier position (P, 3) against each joint state (S, 4 K)."""
    xy = target_positions(joint_states, mission.n_targets)
    return mission.world.pair_costs(positions, xy)
