"""The nearly-constant-velocity target model of the paper (eq. 2).

State ``w = (x, vx, y, vy)`` in m and m/s; ``w_{t+1} = F w_t + K eps_t`` with
``F = [[1, T], [0, 1]] (x) I2`` and ``K = [T^2/2, T]^T (x) I2`` in the paper's Kronecker form,
written here for the interleaved state order (x, vx, y, vy), and ``eps_t ~ N(0, sigma^2 I2)``
an acceleration (m/s^2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bot_env.validation import as_float


def ncv_matrices(dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``F`` (4x4) and ``K`` (4x2) of the NCV model for the state order (x, vx, y, vy)."""
    f1 = np.array([[1.0, dt], [0.0, 1.0]])
    k1 = np.array([[0.5 * dt * dt], [dt]])
    transition = np.kron(np.eye(2), f1)
    gain = np.kron(np.eye(2), k1)
    return transition, gain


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

    @property
    def transition(self) -> np.ndarray:
        """F, shape (4, 4)."""
        return ncv_matrices(self.dt)[0]

    @property
    def noise_gain(self) -> np.ndarray:
        """K, shape (4, 2)."""
        return ncv_matrices(self.dt)[1]

    @property
    def process_covariance(self) -> np.ndarray:
        """Q = sigma^2 K K^T, shape (4, 4)."""
        k = self.noise_gain
        return self.sigma_eps**2 * (k @ k.T)

    def simulate(self, w0: np.ndarray, eps: np.ndarray) -> np.ndarray:
        """Trajectories from initial states and standard-normal noise.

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
        k = k * self.sigma_eps
        out = np.empty((eps.shape[0] + 1, *np.shape(w0)))
        out[0] = w0
        for t in range(eps.shape[0]):
            out[t + 1] = out[t] @ f.T + eps[t] @ k.T
        return out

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
