"""Where a planner's branches start: :class:`BranchState`, what the carrier knows now.

A planner that simulates its own future (:mod:`agents.planning.policy_rollout`) starts N
episodes (*branches*) from the present (:meth:`bot_env.sim.core.Simulator.start_branches`):
only what an agent may know (the time, the carrier's present and previous positions, its TMA's
estimates: :meth:`BranchState.from_decision`), and target futures the planner sampled from its
own belief. The env's truth is never read.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from bot_env.mission import Mission


@dataclass(frozen=True)
class BranchState:
    """The carrier's own knowledge at a decision: where branches start.

    Attributes
    ----------
    time_index : int
        Present time index t0 (prefix included).
    steps_remaining : int
        Controlled steps left R (>= 1).
    carrier_position, carrier_previous : np.ndarray, shape (3,)
        Present position and the one a step earlier (m; their difference gives the velocity).
    tma_mean, tma_cov : np.ndarray, shapes (K, 5), (K, 5, 5), or None
        TMA estimates (x, vx, y, vy, f0), read where ``tma_initialized`` (None: no TMA).
    tma_initialized : np.ndarray of bool, shape (K,) or None
        Which targets have a track.
    """

    time_index: int
    steps_remaining: int
    carrier_position: np.ndarray
    carrier_previous: np.ndarray
    tma_mean: np.ndarray | None = None
    tma_cov: np.ndarray | None = None
    tma_initialized: np.ndarray | None = None

    @classmethod
    def from_decision(cls, info: Mapping[str, Any], carrier_previous: np.ndarray) -> BranchState:
        """The state of a decision view and the carrier's previous position.

        Parameters
        ----------
        info : mapping
            A step's decision view.
        carrier_previous : np.ndarray, shape (3,)
            The carrier's position at the previous time (:func:`prefix_positions` for the
            first decision).
        """
        tma = "tma_mean" in info
        return cls(
            time_index=int(info["time_index"]),
            steps_remaining=int(info["steps_remaining"]),
            carrier_position=np.array(info["carrier_position"], dtype=float),
            carrier_previous=np.array(carrier_previous, dtype=float),
            tma_mean=np.array(info["tma_mean"], dtype=float) if tma else None,
            tma_cov=np.array(info["tma_cov"], dtype=float) if tma else None,
            tma_initialized=np.array(info["tma_initialized"], dtype=bool) if tma else None,
        )


def prefix_positions(mission: Mission, steps: int) -> np.ndarray:
    """The carrier's positions (steps + 1, 3) (m) on its nominal course from the start.

    The simulator's float operations through the prefix (zero moves): the carrier's own past.
    """
    out = np.empty((steps + 1, 3))
    out[0] = mission.scenario.carrier.position
    zero = np.zeros(3)
    for t in range(steps):
        out[t + 1] = out[t] + mission.nominal[t] + zero
    return out


__all__ = ["BranchState", "prefix_positions"]
