"""Optimal quantization of the target chain: grids, cell weights and transition matrices.

This is Algorithm 1 of Zhang, de Saporta, Dufour et al., "Quantization and stochastic control of
trajectories of underwater vehicle in bearings-only tracking" (after Bally & Pagès 2003, section
3.3). The target chain ``w_0 .. w_N`` (``d = 4`` per target, state ``(x, vx, y, vy)`` in m and
m/s; several targets are quantized jointly as one chain, ``d = 8`` for two) is replaced by a
finite chain:

* for each ``t`` an ``M``-point grid ``Gamma_t`` (a Voronoi quantizer);
* the cell weights ``p_t(i) = P(w_t in C_i)``;
* the transition matrices ``P^t_ij = P(w_{t+1} in C_j | w_t in C_i)``,

all estimated from ``NR`` simulated trajectories: grids by extended CLVQ,
``y <- y - gamma_n (y - w_t)`` with ``gamma_n = A / (A + n)`` for the nearest grid point ``y``,
then a few Lloyd passes; weights and transitions counted over the same trajectories.
``method="gaussian"`` (:mod:`agents.planning.gaussian_grids`) quantizes the Gaussian with the
samples' mean and covariance instead (docs/benchmarks.md compares both). Time ``t`` is
quantized as ``samples[:, t] * scales[t]`` with the Euclidean distance (a zero scale removes a
coordinate from the metric at that ``t``); docs/method.md says why :func:`time_to_go_scales`.
"""

from __future__ import annotations

import numpy as np

from agents.planning.gaussian_grids import LearnEffort, gaussian_centers
from agents.planning.quantized_chain import QuantizedChain
from agents.planning.quantizer_config import QuantizerConfig
from agents.planning.vq_kernels import assign, clvq_pass, lloyd_passes
from bot_env.validation import as_float, as_int

__all__ = ["quantize_chain", "time_to_go_scales", "whitened_scales"]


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
        default ones): :func:`time_to_go_scales`, :func:`whitened_scales`.
    transition_matrix : np.ndarray, shape (d, d), optional
        ``F`` of the (joint) target model in original units: grid ``t + 1`` is warm-started
        from ``F grids[t]``, and an empty cell's transition row points at the next point
        nearest to ``F`` times its grid point. Without it, grid ``t + 1`` starts from random
        samples at ``t + 1`` and empty rows point at the next point nearest to the same point.
    seed : int
        Seed of the initial draws (and of the fresh draws of ``method="gaussian"``); same
        inputs and seed give identical results.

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
    """The grids of every time in turn (grid ``t + 1`` warm-started from grid ``t``).

    Returns the ``N + 1`` grids (M, d, original units), the Voronoi centres (N + 1, M, d,
    scaled), the cell of every sample (NR, N + 1) and the distortion per time (scaled).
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
            start = (
                _distinct_draw(x, m, rng) if warm is None else _propagated_start(warm, x, m, rng)
            )
            c = _clvq_centers(x, start, config)
            idx, d2 = _cells(x, c)
            grid = _cell_means(x_all[:, t], idx, c, scales[t])
        centers[t] = c
        cells[:, t] = idx
        distortion[t] = d2.mean()
        grids.append(grid)
    return grids, centers, cells, distortion


def _clvq_centers(x: np.ndarray, start: np.ndarray, config: QuantizerConfig) -> np.ndarray:
    """Centres (M, d) learnt on the samples ``x`` (NR, d): one CLVQ pass from ``start``, then Lloyd.

    Extended CLVQ processes each trajectory through all ``t`` in turn, but the update of grid
    ``t`` only reads the sample and grid at ``t``: one pass per ``t`` gives the same grids.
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
    is ``E[w | x in C_i]`` under the fitted joint Gaussian law of ``(w, x)``,
    ``mean(w) + cov(w, x) cov(x)^+ (c_i - mean(x))``: ``c_i / scale`` where ``scale > 0``
    (full rank), the regression on the metric's coordinates where ``scale = 0``.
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


def time_to_go_scales(n_steps: int, dt: float, n_targets: int = 1) -> np.ndarray:
    """The time-to-go metric: positions in m, velocities times the time left ``(N - t) T``.

    Parameters
    ----------
    n_steps : int
        Horizon ``N`` (the chain has ``N + 1`` times).
    dt : float
        Time step ``T`` (s).
    n_targets : int
        Number of targets stacked in the state (``d = 4 n_targets``, order (x, vx, y, vy)
        per target).

    Returns
    -------
    np.ndarray, shape (N + 1, 4 n_targets)
        ``(1, (N - t) T, 1, (N - t) T)`` per target (metres of future displacement).
    """
    n_steps = as_int(n_steps, "n_steps", ge=0)
    dt = as_float(dt, "dt", gt=0, unit="s")
    n_targets = as_int(n_targets, "n_targets", ge=1)
    togo = (n_steps - np.arange(n_steps + 1)) * dt
    one = np.stack([np.ones_like(togo), togo, np.ones_like(togo), togo], axis=1)
    return np.tile(one, (1, n_targets))


def whitened_scales(samples: np.ndarray) -> np.ndarray:
    """The (diagonal) whitening metric: each coordinate divided by its marginal std at ``t``.

    Parameters
    ----------
    samples : np.ndarray, shape (NR, N + 1, d)
        Simulated trajectories.

    Returns
    -------
    np.ndarray, shape (N + 1, d)
        ``1 / std(samples[:, t, k])``; 0 where the std is 0 (a known coordinate).
    """
    std = np.asarray(samples, dtype=float).std(axis=0)
    out = np.zeros_like(std)
    np.divide(1.0, std, out=out, where=std > 0)
    return out
