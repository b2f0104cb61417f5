"""Optimal quantization of the target chain: grids, cell weights and transition matrices.

This is Algorithm 1 of Zhang, de Saporta, Dufour et al., "Quantization and stochastic control of
trajectories of underwater vehicle in bearings-only tracking" (after Bally & Pagès 2003, section
3.3). The target chain ``w_0 .. w_N`` (``d = 4`` per target, state ``(x, vx, y, vy)`` in m and
m/s; several targets are quantized jointly as one chain, ``d = 8`` for two) is replaced by a
finite chain:

* for each ``t`` an ``M``-point grid ``Gamma_t`` (a Voronoi quantizer);
* the cell weights ``p_t(i) = P(w_t in C_i)``;
* the transition matrices ``P^t_ij = P(w_{t+1} in C_j | w_t in C_i)``,

all estimated from ``NR`` simulated trajectories. The grids are learnt by extended CLVQ
(competitive learning vector quantization): for every sample ``w_t``, the nearest grid point
``y`` moves toward it, ``y <- y - gamma_n (y - w_t)`` with ``gamma_n = A / (A + n)``; a few
Lloyd (k-means) passes then refine them. Weights and transitions are counted over the same
trajectories.

Methods
-------
``QuantizerConfig(method="clvq")`` (the default, above) learns the grids on the ``NR``
trajectories themselves, so its grids are limited by them: on ``N(0, I_d)`` with
``NR = 20,000`` and ``M = 50 .. 500`` they are 1.2-6.9% (``d = 4, 8``), up to 26% (``d = 2``)
and x1.9-x13 (``d = 1``) above the best known distortion, and the distortion it reports
(in-sample) is 2-35% below the out-of-sample one. ``method="gaussian"``
(:mod:`agents.planning.gaussian_grids`) uses the fact that each time's law of the target chain
is Gaussian: the grid quantizes the Gaussian with the samples' mean and covariance, from a
cached optimal grid of ``N(0, I_r)`` (isotropic law; exact in 1-D; within 0.4% of the best
known distortion above) or from CLVQ + Lloyd on fresh draws of the law (anisotropic law, as
the planner's in its time-to-go metric: 0.4-0.8% above, at ~17x the time); weights and
transitions are still counted on the trajectories. ``benchmarks/quantization.py --part
optimality``, ``--part planner_law`` and ``--part planner_decisions`` measure both.

Modules
-------
This module learns the grids (:func:`quantize_chain`); the rest of the quantizer is in

* :mod:`agents.planning.quantizer_config` - :class:`QuantizerConfig`, its settings;
* :mod:`agents.planning.metric_scales` - the metric ``scales[t]`` the grids are learnt in
  (:func:`time_to_go_scales`, the planner's; :func:`whitened_scales`);
* :mod:`agents.planning.quantized_chain` - :class:`QuantizedChain`, the result: its grid
  points and cells, weights and transitions counted on the trajectories, nearest-cell queries;
* :mod:`agents.planning.vq_kernels` - the numba CLVQ and Lloyd kernels;
* :mod:`agents.planning.gaussian_grids` - the grids of ``method="gaussian"`` (the exact 1-D
  optimum in :mod:`agents.planning.normal_1d`).

Time
----
Once the numba kernels are compiled (:mod:`agents.planning.vq_kernels`: 1.3 s the first time,
0.2 s per process afterwards), the default ``NR = 20,000, N = 5, d = 4, M = 100`` quantization
takes about 0.12 s and ``NR = 50,000, N = 40, d = 8, M = 100`` about 3 s (one core). Run
``benchmarks/quantization.py`` for the figures.
"""

from __future__ import annotations

import numpy as np

from agents.planning.gaussian_grids import LearnEffort, gaussian_centers
from agents.planning.quantized_chain import QuantizedChain
from agents.planning.quantizer_config import QuantizerConfig
from agents.planning.vq_kernels import assign, clvq_pass, lloyd_passes

__all__ = ["quantize_chain"]


def quantize_chain(
    samples: np.ndarray,
    config: QuantizerConfig,
    *,
    scales: np.ndarray | None = None,
    transition_matrix: np.ndarray | None = None,
    seed: int = 0,
) -> QuantizedChain:
    """Quantize a simulated chain: grids by CLVQ + Lloyd, weights and transitions by counting.

    With ``config.method == "gaussian"`` the grid of each ``t`` quantizes the Gaussian law with
    the mean and covariance of ``samples[:, t] * scales[t]`` (see
    :func:`agents.planning.gaussian_grids.gaussian_centers`); ``transition_matrix`` then only
    serves the empty rows.

    Parameters
    ----------
    samples : np.ndarray, shape (NR, N + 1, d)
        Simulated trajectories in original units (m, m/s).
    config : QuantizerConfig
        Grid size ``M``, CLVQ step constant and Lloyd passes (``n_runs`` is not read here:
        every given trajectory is used).
    scales : np.ndarray, shape (N + 1, d), optional
        Metric: time ``t`` is quantized as ``samples[:, t] * scales[t]`` (non-negative;
        default ones). See :mod:`~agents.planning.metric_scales` (:func:`time_to_go_scales`,
        :func:`whitened_scales`).
    transition_matrix : np.ndarray, shape (d, d), optional
        ``F`` of the (joint) target model in original units: grid ``t + 1`` is warm-started
        from ``F grids[t]``, and an empty cell's transition row points at the next point
        nearest to ``F`` times its grid point. Without it, grid ``t + 1`` starts from random
        samples at ``t + 1`` and empty rows point at the next point nearest to the same point.
    seed : int
        Seed of the initial draws (and of the fresh draws of ``method="gaussian"``); same
        inputs and seed give identical results.

    Returns
    -------
    QuantizedChain

    Notes
    -----
    Initialisation: grid 0 is ``M`` distinct samples of ``t = 0`` drawn at random (if fewer
    than ``M`` distinct values exist, e.g. a known initial state, the remaining points repeat
    drawn samples and coincide; their cells stay empty). With ``F``, the points of
    ``F grids[t]`` that coincide in the scaled metric are replaced by fresh random samples of
    ``t + 1``, so that a degenerate grid does not propagate.
    """
    x_all, scales, f = _check_inputs(samples, config, scales, transition_matrix)
    grids, centers, cells, distortion = _learn_grids(
        x_all, scales, f, config, np.random.default_rng(seed)
    )
    return QuantizedChain.from_cells(
        grids,
        cells,
        distortion=distortion,
        scales=scales,
        samples=x_all,
        centers=centers,
        transition_matrix=f,
    )


def _learn_grids(
    x_all: np.ndarray,
    scales: np.ndarray,
    f: np.ndarray | None,
    config: QuantizerConfig,
    rng: np.random.Generator,
) -> tuple[list[np.ndarray], np.ndarray, np.ndarray, np.ndarray]:
    """The grids of every time, in turn (grid ``t + 1`` is warm-started from grid ``t``).

    Returns
    -------
    grids : list of np.ndarray
        ``N + 1`` grids (M, d), original units.
    centers : np.ndarray, shape (N + 1, M, d)
        Voronoi centres, scaled metric.
    cells : np.ndarray, shape (NR, N + 1), int32
        Cell of every sample.
    distortion : np.ndarray, shape (N + 1,)
        Mean squared distance of a sample to its centre, scaled metric.
    """
    n_runs, n_times, d = x_all.shape
    m = config.n_points
    centers = np.empty((n_times, m, d))
    grids: list[np.ndarray] = []
    cells = np.empty((n_runs, n_times), dtype=np.int32)
    distortion = np.empty(n_times)
    for t in range(n_times):
        x = np.ascontiguousarray(x_all[:, t] * scales[t])
        if config.method == "gaussian":
            c, grid = _gaussian_grid(x_all[:, t], x, scales[t], config, rng)
            idx, d2 = _cells(x, c)
        else:
            warm = None if t == 0 or f is None else grids[t - 1] @ f.T * scales[t]
            c = _clvq_centers(x, _initial_centers(x, m, rng, warm), config)
            idx, d2 = _cells(x, c)
            grid = _cell_means(x_all[:, t], idx, c, scales[t])
        centers[t] = c
        cells[:, t] = idx
        distortion[t] = d2.mean()
        grids.append(grid)
    return grids, centers, cells, distortion


def _initial_centers(
    x: np.ndarray, m: int, rng: np.random.Generator, warm: np.ndarray | None
) -> np.ndarray:
    """CLVQ's start (M, d, scaled): random distinct samples, or the warm start ``warm``."""
    return _distinct_draw(x, m, rng) if warm is None else _propagated_start(warm, x, m, rng)


def _clvq_centers(x: np.ndarray, start: np.ndarray, config: QuantizerConfig) -> np.ndarray:
    """Centres (M, d) learnt on the samples ``x`` (NR, d): one CLVQ pass from ``start``, then Lloyd.

    Extended CLVQ processes each trajectory through all ``t`` in turn; the update of grid ``t``
    only reads the sample at ``t`` and grid ``t``, so one pass per ``t`` over the ``NR``
    samples (with ``n`` = trajectory number) gives the same grids.
    """
    ct = np.ascontiguousarray(start.T)
    clvq_pass(x, ct, config.gamma_scale * config.n_points)
    lloyd_passes(x, ct, config.lloyd_iters)
    return ct.T


def _cells(x: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nearest centre of every row of ``x`` (NR, d) among ``c`` (M, d), and squared distances."""
    idx = np.empty(x.shape[0], dtype=np.int64)
    return idx, assign(x, np.ascontiguousarray(c.T), idx)


def _gaussian_grid(
    w: np.ndarray,
    x: np.ndarray,
    scale: np.ndarray,
    config: QuantizerConfig,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """Centres (M, d, scaled) and grid points (M, d, original units) of ``method="gaussian"``.

    ``x = w * scale`` (NR, d). The centres quantize ``N(mean(x), cov(x))``; grid point ``i``
    is the conditional mean ``E[w | x in C_i]`` under the fitted joint Gaussian law of
    ``(w, x)``, ``mean(w) + cov(w, x) cov(x)^+ (c_i - mean(x))`` with ``c_i`` the centre (the
    cell's centroid at a Lloyd fixed point): ``c_i / scale`` where ``scale > 0`` and the
    cov(x) has full rank, the regression on the metric's coordinates where ``scale = 0``.
    """
    mu_w = w.mean(axis=0)
    mu_x = mu_w * scale
    d = w.shape[1]
    cov_w = np.cov(w, rowvar=False).reshape(d, d) if w.shape[0] > 1 else np.zeros((d, d))
    cov_x = cov_w * np.outer(scale, scale)
    effort = LearnEffort(
        clvq_samples=config.fresh_samples,
        gamma_scale=config.gamma_scale,
        lloyd_iters=config.lloyd_iters,
        lloyd_samples=config.fresh_batch,
    )
    c = gaussian_centers(
        mu_x, cov_x, config.n_points, rng, isotropy_tol=config.isotropy_tol, effort=effort
    )
    gain = (cov_w * scale) @ np.linalg.pinv(cov_x, rcond=1e-9, hermitian=True)
    return np.ascontiguousarray(c), mu_w + (c - mu_x) @ gain.T


def _check_inputs(
    samples: np.ndarray,
    config: QuantizerConfig,
    scales: np.ndarray | None,
    transition_matrix: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Validate shapes and values; return float arrays (samples, scales, F or None)."""
    if not isinstance(config, QuantizerConfig):
        raise TypeError(f"config must be a QuantizerConfig, got {type(config).__name__}")
    x = np.asarray(samples, dtype=float)
    if x.ndim != 3 or x.shape[0] < 1 or x.shape[1] < 1 or x.shape[2] < 1:
        raise ValueError(f"samples must have shape (NR, N + 1, d), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("samples must be finite (no NaN or inf)")
    shape = x.shape[1:]
    s = np.ones(shape) if scales is None else np.asarray(scales, dtype=float)
    if s.shape != shape:
        raise ValueError(f"scales must have shape (N + 1, d) = {shape}, got {s.shape}")
    if not np.all(np.isfinite(s)) or np.any(s < 0):
        raise ValueError("scales must be finite and non-negative")
    f = None
    if transition_matrix is not None:
        f = np.asarray(transition_matrix, dtype=float)
        if f.shape != (shape[1], shape[1]) or not np.all(np.isfinite(f)):
            raise ValueError(
                f"transition_matrix must be a finite ({shape[1]}, {shape[1]}) matrix, "
                f"got shape {f.shape}"
            )
    return x, s, f


def _distinct_draw(x: np.ndarray, m: int, rng: np.random.Generator) -> np.ndarray:
    """``m`` distinct rows of ``x`` (NR, d) at random; repeats drawn rows if too few exist."""
    order = rng.permutation(x.shape[0])
    head = order[: min(x.shape[0], 4 * m)]
    picked = _first_unique(x[head], m)
    if picked.shape[0] < m and head.size < order.size:
        picked = _first_unique(x[order], m)
    if picked.shape[0] < m:
        extra = picked[rng.integers(0, picked.shape[0], m - picked.shape[0])]
        picked = np.concatenate([picked, extra])
    return np.ascontiguousarray(picked)


def _first_unique(rows: np.ndarray, m: int) -> np.ndarray:
    """The first ``m`` distinct rows of ``rows``, in their order of appearance."""
    _, first = np.unique(rows, axis=0, return_index=True)
    return rows[np.sort(first)[:m]]


def _propagated_start(
    start: np.ndarray, x: np.ndarray, m: int, rng: np.random.Generator
) -> np.ndarray:
    """Warm start ``start`` (M, d, scaled) with coinciding points replaced by random samples."""
    kept = _first_unique(start, m)
    if kept.shape[0] < m:
        fresh = _distinct_draw(x, m, rng)
        kept = _first_unique(np.concatenate([kept, fresh]), m)
        if kept.shape[0] < m:
            kept = np.concatenate([kept, fresh[: m - kept.shape[0]]])
    return np.ascontiguousarray(kept)


def _cell_means(w: np.ndarray, idx: np.ndarray, c: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Grid in original units: mean of the samples ``w`` (NR, d) in each cell.

    Empty cells: the centre ``c`` unscaled where ``scale > 0``, the mean of all samples elsewhere.
    """
    m, d = c.shape
    counts = np.bincount(idx, minlength=m).astype(float)
    sums = np.stack([np.bincount(idx, w[:, k], minlength=m) for k in range(d)], axis=1)
    fallback = np.where(scale > 0, c / np.where(scale > 0, scale, 1.0), w.mean(axis=0))
    return np.where(counts[:, None] > 0, sums / np.maximum(counts, 1.0)[:, None], fallback)
