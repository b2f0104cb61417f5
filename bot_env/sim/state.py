"""The state of N episodes of one scenario, as arrays: :class:`EpisodeArrays`.

Row ``i`` of every array is episode ``i``. What is drawn at ``reset`` (the targets' whole true
trajectory, the measurement noise and the detection draws of every time) is held here with
the carrier's own state, so that a seed fixes the episode whatever the actions. The TMA's
filters are the :class:`~bot_env.tma.bank.FilterBank` beside it (:class:`bot_env.sim.core.
Simulator`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class EpisodeArrays:
    """N episodes of T + 1 times, K targets and A actions.

    Attributes
    ----------
    t : np.ndarray of int64, shape (N,)
        Present time index (the filtering-only prefix included).
    controlled : np.ndarray of int64, shape (N,)
        Controlled steps taken.
    carrier : np.ndarray, shape (N, 3)
        Carrier position now (x east, y north, z down; m).
    carrier_prev : np.ndarray, shape (N, 3)
        Carrier position one step earlier (its present velocity is the difference over the
        time step; at time index 0 the nominal course's).
    targets : np.ndarray, shape (N, T + 1, K, 4)
        True target states (x, vx, y, vy) at every time (m, m/s).
    meas_noise : np.ndarray, shape (N, T + 1, K, 2)
        Standard-normal bearing and frequency noise of the measurement at every time.
    detect_draws : np.ndarray, shape (N, T + 1, K)
        Uniform [0, 1) detection draws of every time.
    mask : np.ndarray of bool, shape (N, A)
        The moves accepted for the next decision.
    no_feasible_move : np.ndarray of bool, shape (N,)
        The mask is the holding-course fallback (no move is feasible).
    detected : np.ndarray of bool, shape (N, K)
        Which targets the carrier detected at the present time.
    """

    t: np.ndarray
    controlled: np.ndarray
    carrier: np.ndarray
    carrier_prev: np.ndarray
    targets: np.ndarray
    meas_noise: np.ndarray
    detect_draws: np.ndarray
    mask: np.ndarray
    no_feasible_move: np.ndarray
    detected: np.ndarray

    @classmethod
    def zeros(cls, n: int, total_steps: int, n_targets: int, n_actions: int) -> EpisodeArrays:
        """Arrays for ``n`` episodes of ``total_steps`` steps (all zero, masks all True)."""
        k = n_targets
        return cls(
            t=np.zeros(n, dtype=np.int64),
            controlled=np.zeros(n, dtype=np.int64),
            carrier=np.zeros((n, 3)),
            carrier_prev=np.zeros((n, 3)),
            targets=np.zeros((n, total_steps + 1, k, 4)),
            meas_noise=np.zeros((n, total_steps + 1, k, 2)),
            detect_draws=np.zeros((n, total_steps + 1, k)),
            mask=np.ones((n, n_actions), dtype=bool),
            no_feasible_move=np.zeros(n, dtype=bool),
            detected=np.zeros((n, k), dtype=bool),
        )

    @property
    def n(self) -> int:
        """Number of episodes N."""
        return int(self.t.size)

    def present_targets(self, rows: np.ndarray) -> np.ndarray:
        """True target states now (n, K, 4) of episodes ``rows``."""
        return self.targets[rows, self.t[rows]]


__all__ = ["EpisodeArrays"]
