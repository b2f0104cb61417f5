"""Everything random in an episode, drawn at its reset from the episode's own generator.

In this order: the standard normals of each target's initial state (4 per target), the
targets' accelerations of every step, the measurement noise and the detection draws of every
time. So a seed fixes the episode whatever the actions, in the single and the vector env.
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
        means, vecs, scales = [], [], []
        for tgt in targets:
            vals, v = np.linalg.eigh(np.asarray(tgt.initial_cov, dtype=float))
            means.append(np.asarray(tgt.initial_mean, dtype=float))
            vecs.append(v)
            scales.append(np.sqrt(np.clip(vals, 0, None)))
        return cls(
            mean=np.stack(means),
            vecs=np.ascontiguousarray(np.stack(vecs)),
            scale=np.stack(scales),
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
        As :class:`~bot_env.sim.state.EpisodeArrays`'s.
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


__all__ = ["EpisodeDraws", "TargetLaws", "initial_states"]
