"""The arrays of N episodes of one scenario: their state, what they observed, what they know.

Row ``i`` of every array is episode ``i``. :class:`EpisodeArrays` holds what is drawn at
``reset`` (the targets' whole true trajectory, the measurement noise and the detection draws of
every time) with the carrier's own state, so that a seed fixes the episode whatever the
actions; the TMA's filters are the :class:`~bot_env.tma.bank.FilterBank` beside it.
:class:`Outcome` is one observation of n episodes, :class:`Belief` what the carrier knows.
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
        Carrier position one step earlier (its velocity is the difference over the time step).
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

    def present_targets(self, rows: np.ndarray) -> np.ndarray:
        """True target states now (n, K, 4) of episodes ``rows``."""
        return self.targets[rows, self.t[rows]]


@dataclass(slots=True)
class Outcome:
    """One observation of n episodes (after a reset's or a step's move), from the true state.

    Attributes
    ----------
    rows : np.ndarray of int64, shape (n,)
        The episodes.
    cost : np.ndarray, shape (n,)
        Stage cost (dB).
    cw, cs : np.ndarray, shape (n, K)
        ``C^W`` (TL target -> carrier) and ``C^S`` (TL carrier -> target), dB.
    hide_factor : np.ndarray, shape (n, K), or None
        ``f(C^S)`` of the detect-and-hide cost (None for the detection cost).
    signal_excess : np.ndarray, shape (n, K)
        Of each target's tonal at the carrier's sonar (dB).
    counter_signal_excess : np.ndarray, shape (n, K)
        Of the carrier's radiated noise at each target's sonar (dB).
    detected, counter_detected : np.ndarray of bool, shape (n, K)
        The carrier detects target k; target k detects the carrier (``counter_signal_excess
        > 0``).
    requested, applied : np.ndarray of int64, shape (n,), or None
        The action sent and the one applied (None: no move, a reset's observation).
    tma_repaired : np.ndarray of bool, shape (n,)
        A TMA covariance of the episode was repaired at this time.
    tma_reinitialized : np.ndarray of bool, shape (n, K)
        The TMA's divergence test restarted target k's track at this time.
    """

    rows: np.ndarray
    cost: np.ndarray
    cw: np.ndarray
    cs: np.ndarray
    hide_factor: np.ndarray | None
    signal_excess: np.ndarray
    counter_signal_excess: np.ndarray
    detected: np.ndarray
    counter_detected: np.ndarray
    requested: np.ndarray | None
    applied: np.ndarray | None
    tma_repaired: np.ndarray
    tma_reinitialized: np.ndarray

    @property
    def replaced(self) -> np.ndarray:
        """Bool (n,): the applied move is not the requested one (it was infeasible)."""
        if self.requested is None or self.applied is None:
            return np.zeros(self.rows.size, dtype=bool)
        return self.requested != self.applied


@dataclass(slots=True)
class Belief:
    """What the carrier knows of the targets of n episodes now.

    Attributes
    ----------
    mean : np.ndarray, shape (n, K, 4)
        (x, vx, y, vy): the known state (scenarios 1-2) or the TMA mean (0 without a track).
    cov : np.ndarray, shape (n, K, 4, 4)
        Zero for a known state; the TMA covariance (the identity without a track).
    known : np.ndarray of bool, shape (n, K)
        The target has an estimate.
    tma_mean, tma_cov : np.ndarray, shapes (n, K, 5), (n, K, 5, 5), or None
        The TMA's estimates with f0 (NaN without a track); None without TMA.
    tma_initialized : np.ndarray of bool, shape (n, K), or None
        Which targets have a track; None without TMA.
    """

    mean: np.ndarray
    cov: np.ndarray
    known: np.ndarray
    tma_mean: np.ndarray | None = None
    tma_cov: np.ndarray | None = None
    tma_initialized: np.ndarray | None = None


__all__ = ["Belief", "EpisodeArrays", "Outcome"]
