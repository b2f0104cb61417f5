"""The arrays of N episodes of one scenario: their draws, state, observations and belief.

Row ``i`` of every array is episode ``i``. Everything random is drawn at ``reset`` from the
episode's own generator in a fixed order (:class:`EpisodeDraws`), so that a seed fixes the
episode whatever the actions; :class:`EpisodeArrays` holds those draws with the carrier's own
state (the TMA's filters are the :class:`~bot_env.tma.bank.FilterBank` beside it).
:class:`Outcome` is one observation of n episodes, :class:`Belief` what the carrier knows.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from bot_env.models.targets import ncv_paths


@dataclass(frozen=True)
class TargetLaws:
    """What the scenario says of its K targets: their initial law and motion model.

    Attributes
    ----------
    mean : np.ndarray, shape (K, 4)
        Mean of the initial state (x, vx, y, vy) (m, m/s).
    vecs, scale : np.ndarray, shapes (K, 4, 4), (K, 4)
        Eigenvectors (columns) of the initial covariance and the roots of its eigenvalues
        (negative ones clipped to 0).
    transition, gain : np.ndarray, shapes (K, 4, 4), (K, 4, 2)
        Each target's ``F`` and ``K sigma_eps``.
    """

    mean: np.ndarray
    vecs: np.ndarray
    scale: np.ndarray
    transition: np.ndarray
    gain: np.ndarray

    @classmethod
    def from_targets(cls, targets: Sequence) -> TargetLaws:
        """From the scenario's targets (:class:`bot_env.scenario.TargetConfig`)."""
        eig = [np.linalg.eigh(np.asarray(t.initial_cov, dtype=float)) for t in targets]
        return cls(
            mean=np.stack([np.asarray(t.initial_mean, dtype=float) for t in targets]),
            vecs=np.ascontiguousarray(np.stack([v for _, v in eig])),
            scale=np.stack([np.sqrt(np.clip(w, 0, None)) for w, _ in eig]),
            transition=np.stack([t.model.transition for t in targets]),
            gain=np.stack([t.model.noise_gain * t.model.sigma_eps for t in targets]),
        )


@njit(cache=True)
def initial_states(mean: np.ndarray, vecs: np.ndarray, scale: np.ndarray, z: np.ndarray):
    """``mean_k + V_k (s_k * z)`` of every episode and target: float64 (n, K, 4).

    Parameters
    ----------
    mean, vecs, scale : np.ndarray, shapes (K, 4), (K, 4, 4), (K, 4)
        :class:`TargetLaws`'s.
    z : np.ndarray, shape (n, K, 4)
        Standard normals.
    """
    n, k_n = z.shape[0], z.shape[1]
    out = np.empty((n, k_n, 4))
    for i in range(n):
        for k in range(k_n):
            for r in range(4):
                acc = 0.0
                for c in range(4):
                    acc += vecs[k, r, c] * (scale[k, c] * z[i, k, c])
                out[i, k, r] = mean[k, r] + acc
    return out


@dataclass(frozen=True)
class EpisodeDraws:
    """The draws of n episodes.

    Attributes
    ----------
    z0, eps : np.ndarray, shapes (n, K, 4), (n, T, K, 2)
        Standard normals of the initial target states and of every step's accelerations.
    meas_noise, detect_draws : np.ndarray, shapes (n, T + 1, K, 2), (n, T + 1, K)
        As :class:`EpisodeArrays`'s.
    """

    z0: np.ndarray
    eps: np.ndarray
    meas_noise: np.ndarray
    detect_draws: np.ndarray

    @classmethod
    def draw(
        cls, rngs: Sequence[np.random.Generator], total_steps: int, n_targets: int
    ) -> EpisodeDraws:
        """One episode per generator, each drawn from its own generator in the fixed order."""
        m, k, steps = len(rngs), n_targets, total_steps
        z0 = np.empty((m, k, 4))
        eps = np.empty((m, steps, k, 2))
        noise = np.empty((m, steps + 1, k, 2))
        detect = np.empty((m, steps + 1, k))
        for j, rng in enumerate(rngs):
            for q in range(k):
                z0[j, q] = rng.standard_normal(4)
            eps[j] = rng.standard_normal((steps, k, 2))
            noise[j] = rng.standard_normal((steps + 1, k, 2))
            detect[j] = rng.random((steps + 1, k))
        return cls(z0, eps, noise, detect)

    def target_paths(self, laws: TargetLaws) -> np.ndarray:
        """The true target trajectories (n, T + 1, K, 4) these draws give under ``laws``."""
        w0 = initial_states(laws.mean, laws.vecs, laws.scale, self.z0)
        eps = np.ascontiguousarray(self.eps.transpose(1, 0, 2, 3))
        return ncv_paths(w0, eps, laws.transition, laws.gain).transpose(1, 0, 2, 3)


@dataclass
class EpisodeArrays:
    """N episodes of T + 1 times, K targets and A actions.

    Attributes
    ----------
    t, controlled : np.ndarray of int64, shape (N,)
        Present time index (the filtering-only prefix included) and controlled steps taken.
    carrier, carrier_prev : np.ndarray, shape (N, 3)
        Carrier position (x east, y north, z down; m) now and one step earlier.
    targets : np.ndarray, shape (N, T + 1, K, 4)
        True target states (x, vx, y, vy) at every time (m, m/s).
    meas_noise, detect_draws : np.ndarray, shapes (N, T + 1, K, 2), (N, T + 1, K)
        Standard-normal bearing and frequency noise, and uniform [0, 1) detection draws.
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
    rows, cost : np.ndarray, shape (n,)
        The episodes (int64) and their stage cost (dB).
    cw, cs : np.ndarray, shape (n, K)
        ``C^W`` (TL target -> carrier) and ``C^S`` (TL carrier -> target), dB.
    hide_factor : np.ndarray, shape (n, K), or None
        ``f(C^S)`` of the detect-and-hide cost (None for the detection cost).
    signal_excess, counter_signal_excess : np.ndarray, shape (n, K)
        Of each target's tonal at the carrier's sonar, of the carrier's noise at the target's (dB).
    detected, counter_detected : np.ndarray of bool, shape (n, K)
        The carrier detects target k; target k detects the carrier (counter signal excess > 0).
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
    tma_mean, tma_cov, tma_initialized : np.ndarray, shapes (n, K, 5), (n, K, 5, 5), (n, K)
        The TMA's estimates with f0 (NaN without a track) and which targets have a track (bool);
        None without TMA.
    """

    mean: np.ndarray
    cov: np.ndarray
    known: np.ndarray
    tma_mean: np.ndarray | None = None
    tma_cov: np.ndarray | None = None
    tma_initialized: np.ndarray | None = None


__all__ = ["Belief", "EpisodeArrays", "EpisodeDraws", "Outcome", "TargetLaws", "initial_states"]
