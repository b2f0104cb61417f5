"""The quantized target chain: grids, cell weights, transition matrices, and queries on them.

What :func:`agents.planning.quantization.quantize_chain` returns and the planner's DP consumes.
The cells are the Voronoi cells of the *centres* (scaled space): ``nearest(t, samples[:, t])``
equals ``cell_of_sample[:, t]`` exactly. The grid points (original units) are the cell means
of the training samples, the conditional expectation the paper's stationary quantizer carries
(with ``method="gaussian"``, under the fitted Gaussian law instead); after the Lloyd passes
``grids[t] * scales[t]`` and ``centers[t]`` agree closely (exactly at a Lloyd fixed point).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from agents.planning.vq_kernels import assign

__all__ = ["QuantizedChain"]


@dataclass(eq=False)
class QuantizedChain:
    """A finite-state approximation of the target chain ``w_0 .. w_N``.

    Attributes
    ----------
    grids : list of np.ndarray
        ``N + 1`` arrays of shape (M, d), original units (m, m/s): the mean of the training
        samples in each cell.
    weights : np.ndarray, shape (N + 1, M)
        Cell probabilities ``P(w_t in C_i)`` (training-sample frequencies); rows sum to 1.
    transitions : list of np.ndarray
        ``N`` arrays (M, M): ``P^t_ij = P(w_{t+1} in C_j | w_t in C_i)``, counted over
        consecutive times (:meth:`transition_between`); rows sum to 1.
    distortion : np.ndarray, shape (N + 1,)
        Mean squared distance of a training sample to its centre, in the scaled metric (with
        ``method="clvq"``, in-sample: below the distortion on fresh draws).
    scales : np.ndarray, shape (N + 1, d)
        The metric: cells are Voronoi cells of ``centers[t]`` for ``w * scales[t]``.
    cell_of_sample : np.ndarray, shape (NR, N + 1), int32
        Cell of every training sample (for cell-averaged costs).
    samples : np.ndarray, shape (NR, N + 1, d)
        The training trajectories (original units; the caller's array, not copied).
    centers : np.ndarray, shape (N + 1, M, d), optional
        Voronoi centres in the scaled metric. Default ``grids[t] * scales[t]``.
    transition_matrix : np.ndarray, shape (d, d), optional
        The ``F`` used for empty rows (None: identity).

    Notes
    -----
    With a known initial state the ``M`` points of grid 0 coincide and cell 0 (nearest-point
    ties go to the lowest index) gets all the mass; no NaN appears.
    """

    grids: list[np.ndarray]
    weights: np.ndarray
    transitions: list[np.ndarray]
    distortion: np.ndarray
    scales: np.ndarray
    cell_of_sample: np.ndarray
    samples: np.ndarray
    centers: np.ndarray | None = None
    transition_matrix: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.centers is None:
            self.centers = np.stack(
                [
                    np.asarray(g, dtype=float) * s
                    for g, s in zip(self.grids, self.scales, strict=True)
                ]
            )

    @classmethod
    def from_cells(
        cls,
        grids: list[np.ndarray],
        cell_of_sample: np.ndarray,
        *,
        distortion: np.ndarray,
        scales: np.ndarray,
        samples: np.ndarray,
        centers: np.ndarray | None = None,
        transition_matrix: np.ndarray | None = None,
    ) -> QuantizedChain:
        """The chain whose weights and one-step transitions are counted from the cells.

        The arguments are the attributes of the same names: ``weights[t]`` are the
        frequencies of the cells at ``t``, ``transitions[t]`` :meth:`transition_between`
        ``(t, t + 1)``.
        """
        n_runs, n_times = cell_of_sample.shape
        m = grids[0].shape[0]
        counts = [np.bincount(cell_of_sample[:, t], minlength=m) for t in range(n_times)]
        chain = cls(
            grids=grids,
            weights=np.stack(counts) / n_runs,
            transitions=[],
            distortion=distortion,
            scales=scales,
            cell_of_sample=cell_of_sample,
            samples=samples,
            centers=centers,
            transition_matrix=transition_matrix,
        )
        chain.transitions = [chain.transition_between(t, t + 1) for t in range(n_times - 1)]
        return chain

    @property
    def n_steps(self) -> int:
        """Horizon ``N``."""
        return len(self.grids) - 1

    def nearest(self, t: int, w: np.ndarray) -> np.ndarray | int:
        """Index of the cell of ``w`` at time ``t`` (nearest centre in the scaled metric).

        Parameters
        ----------
        t : int
            Time index, 0..N.
        w : np.ndarray, shape (..., d)
            States in original units.

        Returns
        -------
        int or np.ndarray of shape (...), int
            An int for a single state ``(d,)``. Ties go to the lowest index.
        """
        t = self._check_t(t)
        w = np.asarray(w, dtype=float)
        if self.centers is None:
            raise ValueError("QuantizedChain.nearest: the chain has no centres (built by hand?)")
        d = self.centers.shape[2]
        if w.shape[-1:] != (d,):
            raise ValueError(f"w must have shape (..., {d}), got {w.shape}")
        x = np.ascontiguousarray((w * self.scales[t]).reshape(-1, d))
        idx = np.empty(x.shape[0], dtype=np.int64)
        assign(x, np.ascontiguousarray(self.centers[t].T), idx)
        if w.ndim == 1:
            return int(idx[0])
        return idx.reshape(w.shape[:-1])

    def transition_between(self, t0: int, t1: int) -> np.ndarray:
        """``P(w_{t1} in C_j | w_{t0} in C_i)`` (M, M) counted directly from ``t0`` to ``t1``.

        Not a product of one-step matrices (the quantized chain is not exactly Markov). An
        empty row puts probability 1 on the point of grid ``t1`` nearest to
        ``F^(t1 - t0) grids[t0][i]``.
        """
        t0, t1 = self._check_span(t0, t1, "transition_between")
        m = self.weights.shape[1]
        i, j = self.cell_of_sample[:, t0], self.cell_of_sample[:, t1]
        counts = (
            np.bincount(i.astype(np.int64) * m + j, minlength=m * m).reshape(m, m).astype(float)
        )
        totals = counts.sum(axis=1)
        out = counts / np.maximum(totals, 1.0)[:, None]
        empty = np.flatnonzero(totals == 0)
        if empty.size:
            start = self.grids[t0][empty]
            if self.transition_matrix is not None:
                start = start @ np.linalg.matrix_power(self.transition_matrix, t1 - t0).T
            out[empty, self.nearest(t1, start)] = 1.0
        return out

    def chained_transition(self, t0: int, t1: int) -> np.ndarray:
        """Product ``P^{t0} P^{t0+1} ... P^{t1-1}`` of the one-step matrices, shape (M, M)."""
        t0, t1 = self._check_span(t0, t1, "chained_transition")
        out = np.eye(self.weights.shape[1])
        for t in range(t0, t1):
            out = out @ self.transitions[t]
        return out

    def _check_t(self, t: int) -> int:
        if (
            isinstance(t, bool)
            or not isinstance(t, (int, np.integer))
            or not 0 <= t <= self.n_steps
        ):
            raise ValueError(f"t must be an integer in [0, {self.n_steps}], got {t!r}")
        return int(t)

    def _check_span(self, t0: int, t1: int, name: str) -> tuple[int, int]:
        t0, t1 = self._check_t(t0), self._check_t(t1)
        if t1 < t0:
            raise ValueError(f"{name} needs t0 <= t1, got t0={t0}, t1={t1}")
        return t0, t1
