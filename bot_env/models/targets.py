"""The nearly-constant-velocity target model of the paper (eq. 2).

State ``w = (x, vx, y, vy)`` in m and m/s; ``w_{t+1} = F w_t + K eps_t`` with
``F = [[1, T], [0, 1]] (x) I2`` and ``K = [T^2/2, T]^T (x) I2`` in the paper's Kronecker form,
written here for the interleaved state order (x, vx, y, vy), and ``eps_t ~ N(0, sigma^2 I2)``
an acceleration (m/s^2).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numba import njit

from bot_env.validation import as_float


def ncv_matrices(dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``F`` (4x4) and ``K`` (4x2) of the NCV model for the state order (x, vx, y, vy)."""
    f1 = np.array([[1.0, dt], [0.0, 1.0]])
    k1 = np.array([[0.5 * dt * dt], [dt]])
    transition = np.kron(np.eye(2), f1)
    gain = np.kron(np.eye(2), k1)
    return transition, gain


def _read_only(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@njit(cache=True)
def ncv_paths(w0: np.ndarray, eps: np.ndarray, f: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Target paths ``w_{t+1} = F_k w_t + G_k eps_t`` of B runs of K targets (numba).

    The one implementation of the targets' motion (true targets and sampled futures); each
    (run, target) in a fixed order of operations, so a path does not depend on its batch.

    Parameters
    ----------
    w0 : np.ndarray, shape (B, K, 4)
        Initial states (x, vx, y, vy) (m, m/s).
    eps : np.ndarray, shape (N, B, K, 2)
        Standard-normal accelerations of each step.
    f : np.ndarray, shape (K, 4, 4)
        Each target's ``F``.
    g : np.ndarray, shape (K, 4, 2)
        Each target's ``K sigma_eps`` (m/s^2 per unit draw).

    Returns
    -------
    np.ndarray, shape (N + 1, B, K, 4)
        States at t = 0..N.
    """
    n, b_n, k_n = eps.shape[0], w0.shape[0], w0.shape[1]
    out = np.empty((n + 1, b_n, k_n, 4))
    for b in range(b_n):
        for k in range(k_n):
            for r in range(4):
                out[0, b, k, r] = w0[b, k, r]
            for t in range(n):
                for r in range(4):
                    acc = 0.0
                    for c in range(4):
                        acc += f[k, r, c] * out[t, b, k, c]
                    for j in range(2):
                        acc += g[k, r, j] * eps[t, b, k, j]
                    out[t + 1, b, k, r] = acc
    return out


@dataclass(frozen=True)
class NCVTargetModel:
    """One target's motion law.

    Attributes
    ----------
    dt : float
        Time step T (s).
    sigma_eps : float
        Acceleration noise standard deviation sigma_eps (m/s^2).
    """

    dt: float
    sigma_eps: float

    def __post_init__(self) -> None:
        as_float(self.dt, "time_step", gt=0, unit="s")
        as_float(self.sigma_eps, "sigma_eps", ge=0, unit="m/s^2")

    @cached_property
    def transition(self) -> np.ndarray:
        """F, shape (4, 4) (read-only; made once)."""
        return _read_only(ncv_matrices(self.dt)[0])

    @cached_property
    def noise_gain(self) -> np.ndarray:
        """K, shape (4, 2) (read-only; made once)."""
        return _read_only(ncv_matrices(self.dt)[1])

    @cached_property
    def process_covariance(self) -> np.ndarray:
        """Q = sigma^2 K K^T, shape (4, 4) (read-only; made once)."""
        k = self.noise_gain
        return _read_only(self.sigma_eps**2 * (k @ k.T))

    def simulate(self, w0: np.ndarray, eps: np.ndarray) -> np.ndarray:
        """Trajectories from initial states and standard-normal noise (:func:`ncv_paths`).

        Parameters
        ----------
        w0 : np.ndarray, shape (..., 4)
            Initial states.
        eps : np.ndarray, shape (N, ..., 2)
            Standard-normal draws (scaled by ``sigma_eps`` here), one per step.

        Returns
        -------
        np.ndarray, shape (N + 1, ..., 4)
            States at t = 0..N.
        """
        f, k = ncv_matrices(self.dt)
        w0 = np.asarray(w0, dtype=float)
        eps = np.asarray(eps, dtype=float)
        batch = np.broadcast_shapes(w0.shape[:-1], eps.shape[1:-1])
        starts = np.ascontiguousarray(np.broadcast_to(w0, (*batch, 4)).reshape(-1, 1, 4))
        draws = np.ascontiguousarray(
            np.broadcast_to(eps, (eps.shape[0], *batch, 2)).reshape(eps.shape[0], -1, 1, 2)
        )
        out = ncv_paths(starts, draws, f[None], (k * self.sigma_eps)[None])
        return out.reshape(eps.shape[0] + 1, *batch, 4)

    def mean_path(self, mean0: np.ndarray, steps: int) -> np.ndarray:
        """The mean ``F^t mean0`` at t = 0..steps, shape (steps + 1, 4) (as :meth:`moments`)."""
        f = self.transition
        out = np.empty((steps + 1, 4))
        m = np.asarray(mean0, dtype=float)
        for t in range(steps + 1):
            out[t] = m
            m = f @ m
        return out

    def moments(
        self, mean0: np.ndarray, cov0: np.ndarray, steps: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """Exact mean (4,) and covariance (4, 4) after ``steps`` steps from N(mean0, cov0)."""
        f = self.transition
        q = self.process_covariance
        m, c = np.asarray(mean0, dtype=float), np.asarray(cov0, dtype=float)
        for _ in range(steps):
            m = f @ m
            c = f @ c @ f.T + q
        return m, c
