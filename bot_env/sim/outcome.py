"""What episodes observed at their present time: :class:`Outcome`, arrays over the episodes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(slots=True)
class Outcome:
    """One observation of n episodes (after a reset's or a step's move), from the true state.

    The scoring terms (cost, losses, signal excess both ways, counter-detection) are computed
    from the true target states, as the reward is; the carrier's own knowledge is the
    simulator's state (:meth:`bot_env.sim.core.Simulator.decision_keys`).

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


__all__ = ["Belief", "Outcome"]
