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

Metric
------
Position (m) and velocity (m/s) are not commensurate, so every ``t`` has a diagonal metric
``scales[t]`` (shape ``(d,)``): the quantizer works on ``samples[:, t] * scales[t]`` with the
Euclidean distance. :func:`time_to_go_scales` gives the planner's choice (velocity times the
time left, ``(N - t) T``, i.e. metres of future displacement); :func:`whitened_scales` divides
each coordinate by its marginal standard deviation. A zero scale removes a coordinate from the
metric at that ``t`` (the grid value of that coordinate is then the cell mean).

Grid points and cells
---------------------
The cells are the Voronoi cells of the *centres* (scaled space, :attr:`QuantizedChain.centers`):
:meth:`QuantizedChain.nearest` projects onto them, and ``nearest(t, samples[:, t])`` equals
``cell_of_sample[:, t]`` exactly. The grid points (:attr:`QuantizedChain.grids`, original units)
are the means of the training samples in each cell, the conditional expectation the paper's
stationary quantizer carries. After the Lloyd passes ``grids[t] * scales[t]`` and ``centers[t]``
agree closely (exactly at a Lloyd fixed point); they may differ slightly when ``lloyd_iters`` is 0.
With ``method="gaussian"`` the grid points are instead the cells' conditional expectations under
the fitted Gaussian law (the centres unscaled, and the regression on the metric's coordinates
for a coordinate of zero scale): the sample cell means would add the training sample's noise.

Compilation
-----------
CLVQ and Lloyd run in numba kernels (:mod:`agents.planning.vq_kernels`), compiled on first
call and cached on disk (about 1.3 s the first time, 0.2 s per process afterwards). Then the
default ``NR = 20,000, N = 5, d = 4, M = 100`` quantization takes about 0.12 s and
``NR = 50,000, N = 40, d = 8, M = 100`` about 3 s (one core). Run
``benchmarks/quantization.py`` for the figures.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from agents.planning.gaussian_grids import LearnEffort, gaussian_centers
from agents.planning.vq_kernels import assign, clvq_pass, lloyd_passes
from bot_env.validation import as_choice, as_float, as_int, check_keys

__all__ = [
    "METHODS",
    "QuantizedChain",
    "QuantizerConfig",
    "quantize_chain",
    "time_to_go_scales",
    "whitened_scales",
]


# --------------------------------------------------------------------------------------------
# configuration
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class QuantizerConfig:
    """Settings of :func:`quantize_chain`.

    Attributes
    ----------
    n_points : int
        Grid size ``M`` (points per time step), >= 1.
    n_runs : int
        Number ``NR`` of simulated trajectories the caller should draw (used both for CLVQ
        and for counting weights and transitions); :func:`quantize_chain` uses every
        trajectory it is given.
    gamma_scale : float
        ``A = gamma_scale * M`` in the CLVQ step ``gamma_n = A / (A + n)``, > 0.
    lloyd_iters : int
        Lloyd (k-means) passes after CLVQ, >= 0 (0 = none). ``"gaussian"``: passes on fresh
        batches of ``fresh_batch`` draws (anisotropic laws only).
    method : str
        How the grids are learnt. ``"clvq"`` (default, the paper's Algorithm 1): CLVQ and Lloyd
        on the ``NR`` given samples. ``"gaussian"``: each time's law is taken as the Gaussian
        with the samples' mean and covariance (exact for the planner's linear-Gaussian target
        chain) and quantized from the law itself
        (:func:`agents.planning.gaussian_grids.gaussian_centers`): a cached optimal grid of
        ``N(0, I_r)`` mapped onto an isotropic law, CLVQ + Lloyd on fresh draws of the law
        for an anisotropic one. Weights and transitions are counted on the samples in both.
    fresh_samples : int
        ``"gaussian"``, anisotropic laws: length of the CLVQ stream of fresh draws, >= 0.
    fresh_batch : int
        ``"gaussian"``, anisotropic laws: fresh draws per Lloyd pass, >= 1.
    isotropy_tol : float
        ``"gaussian"``: a law whose covariance eigenvalues satisfy ``max <= (1 + tol) min``
        (over its non-degenerate axes) is isotropic and gets the mapped standard grid, >= 0.
    """

    n_points: int = 100
    n_runs: int = 20_000
    gamma_scale: float = 10.0
    lloyd_iters: int = 3
    method: str = "clvq"
    fresh_samples: int = 1_000_000
    fresh_batch: int = 200_000
    isotropy_tol: float = 0.25

    def __post_init__(self) -> None:
        for name, value in _validated(vars(self), "quantizer").items():
            object.__setattr__(self, name, value)  # e.g. 100.0 -> 100

    @classmethod
    def from_dict(cls, spec: Mapping[str, Any], field: str = "quantizer") -> QuantizerConfig:
        """Build from a mapping (e.g. a YAML block); unknown keys are rejected.

        Raises
        ------
        bot_env.validation.ConfigError
            Naming the field (``quantizer.n_points`` ...), the value and what is allowed.
        """
        values = check_keys(spec, field, optional=_FIELDS)
        return cls(**_validated({**_DEFAULTS, **values}, field))


METHODS = ("clvq", "gaussian")
_DEFAULTS: dict[str, Any] = {
    "n_points": 100,
    "n_runs": 20_000,
    "gamma_scale": 10.0,
    "lloyd_iters": 3,
    "method": "clvq",
    "fresh_samples": 1_000_000,
    "fresh_batch": 200_000,
    "isotropy_tol": 0.25,
}
_FIELDS = tuple(_DEFAULTS)


def _validated(values: Mapping[str, Any], field: str) -> dict[str, Any]:
    """Check and convert the settings; ``field`` is the dotted prefix used in messages."""
    return {
        "n_points": as_int(values["n_points"], f"{field}.n_points", ge=1),
        "n_runs": as_int(values["n_runs"], f"{field}.n_runs", ge=1),
        "gamma_scale": as_float(values["gamma_scale"], f"{field}.gamma_scale", gt=0),
        "lloyd_iters": as_int(values["lloyd_iters"], f"{field}.lloyd_iters", ge=0),
        "method": as_choice(values["method"], f"{field}.method", METHODS),
        "fresh_samples": as_int(values["fresh_samples"], f"{field}.fresh_samples", ge=0),
        "fresh_batch": as_int(values["fresh_batch"], f"{field}.fresh_batch", ge=1),
        "isotropy_tol": as_float(values["isotropy_tol"], f"{field}.isotropy_tol", ge=0),
    }


# --------------------------------------------------------------------------------------------
# metrics
# --------------------------------------------------------------------------------------------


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
        ``(1, (N - t) T, 1, (N - t) T)`` per target; at ``t = N`` the velocity scale is 0.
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


# --------------------------------------------------------------------------------------------
# the quantized chain
# --------------------------------------------------------------------------------------------


@dataclass(eq=False)
class QuantizedChain:
    """A finite-state approximation of the target chain ``w_0 .. w_N``.

    Attributes
    ----------
    grids : list of np.ndarray
        ``N + 1`` arrays of shape (M, d), original units (m, m/s): grid point ``i`` at ``t`` is
        the mean of the training samples in cell ``i``. For an empty cell it is the centre
        unscaled where ``scales[t] > 0`` and the mean of all samples at ``t`` elsewhere.
        ``method="gaussian"``: ``E[w_t | w_t in C_i]`` under the fitted Gaussian law instead.
    weights : np.ndarray, shape (N + 1, M)
        Cell probabilities ``P(w_t in C_i)`` (training-sample frequencies); rows sum to 1.
    transitions : list of np.ndarray
        ``N`` arrays (M, M): ``P^t_ij = P(w_{t+1} in C_j | w_t in C_i)``, counted over
        consecutive times; rows sum to 1. The row of an empty cell ``i`` puts probability 1 on
        the point of grid ``t + 1`` nearest to ``F grids[t][i]`` (``F`` the transition matrix
        if one was given, else the identity).
    distortion : np.ndarray, shape (N + 1,)
        Mean squared distance of a training sample to its centre, in the scaled metric. With
        ``method="clvq"`` the centres were fitted to these samples, so this under-estimates
        the distortion on fresh draws (by 2-35% for ``NR = 20,000``); with ``"gaussian"`` they
        were not (only the mean and covariance come from the samples).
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
    With a known initial state (all samples equal at ``t = 0``) the ``M`` points of grid 0
    coincide; nearest-point ties go to the lowest index, so cell 0 gets all the mass and the
    other cells are empty (weight 0, transition rows as above). No NaN appears.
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
        """``P(w_{t1} in C_j | w_{t0} in C_i)`` counted directly from ``t0`` to ``t1``.

        Not a product of one-step matrices (the quantized chain is not exactly Markov). An
        empty row puts probability 1 on the point of grid ``t1`` nearest to
        ``F^(t1 - t0) grids[t0][i]``.

        Returns
        -------
        np.ndarray, shape (M, M)
            Rows sum to 1.
        """
        t0, t1 = self._check_t(t0), self._check_t(t1)
        if t1 < t0:
            raise ValueError(f"transition_between needs t0 <= t1, got t0={t0}, t1={t1}")
        return _count_transitions(self, t0, t1)

    def chained_transition(self, t0: int, t1: int) -> np.ndarray:
        """Product ``P^{t0} P^{t0+1} ... P^{t1-1}`` of the one-step matrices, shape (M, M)."""
        t0, t1 = self._check_t(t0), self._check_t(t1)
        if t1 < t0:
            raise ValueError(f"chained_transition needs t0 <= t1, got t0={t0}, t1={t1}")
        out = np.eye(self.weights.shape[1])
        for t in range(t0, t1):
            out = out @ self.transitions[t]
        return out

    def cell_average(self, t: int, values: np.ndarray, empty: np.ndarray | float) -> np.ndarray:
        """Mean of per-sample ``values`` over each cell of grid ``t``.

        Parameters
        ----------
        t : int
            Time index.
        values : np.ndarray, shape (NR,) or (NR, k)
            A function evaluated at the training samples ``samples[:, t]``.
        empty : np.ndarray of shape (M,) or (M, k), or float
            Values used for empty cells (e.g. the function at the grid points).

        Returns
        -------
        np.ndarray, shape (M,) or (M, k)
        """
        t = self._check_t(t)
        values = np.asarray(values, dtype=float)
        m = self.weights.shape[1]
        cells = self.cell_of_sample[:, t]
        counts = np.bincount(cells, minlength=m).astype(float)
        flat = values.reshape(values.shape[0], -1)
        sums = np.stack([np.bincount(cells, flat[:, k], minlength=m) for k in range(flat.shape[1])])
        out = np.array(np.broadcast_to(empty, (m, *values.shape[1:])), dtype=float)
        mean = (sums / np.maximum(counts, 1.0)).T.reshape(m, *values.shape[1:])
        out[counts > 0] = mean[counts > 0]
        return out

    def _check_t(self, t: int) -> int:
        if (
            isinstance(t, bool)
            or not isinstance(t, (int, np.integer))
            or not 0 <= t <= self.n_steps
        ):
            raise ValueError(f"t must be an integer in [0, {self.n_steps}], got {t!r}")
        return int(t)


# --------------------------------------------------------------------------------------------
# building it
# --------------------------------------------------------------------------------------------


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
        default ones). See :func:`time_to_go_scales`, :func:`whitened_scales`.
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
    n_runs, n_times, d = x_all.shape
    m = config.n_points
    a = config.gamma_scale * m
    rng = np.random.default_rng(seed)
    centers = np.empty((n_times, m, d))
    grids: list[np.ndarray] = []
    cells = np.empty((n_runs, n_times), dtype=np.int32)
    distortion = np.empty(n_times)
    for t in range(n_times):
        x = np.ascontiguousarray(x_all[:, t] * scales[t])
        if config.method == "gaussian":
            c, grid = _gaussian_grid(x_all[:, t], x, scales[t], config, rng)
            idx = np.empty(n_runs, dtype=np.int64)
            d2 = assign(x, np.ascontiguousarray(c.T), idx)
            centers[t] = c
            cells[:, t] = idx
            distortion[t] = d2.mean()
            grids.append(grid)
            continue
        if t == 0 or f is None:
            c = _distinct_draw(x, m, rng)
        else:
            c = _propagated_start(grids[t - 1] @ f.T * scales[t], x, m, rng)
        # Extended CLVQ processes each trajectory through all t in turn; the update of grid t
        # only reads the sample at t and grid t, so one pass per t over the NR samples (with
        # n = trajectory number) gives the same grids.
        ct = np.ascontiguousarray(c.T)
        clvq_pass(x, ct, a)
        lloyd_passes(x, ct, config.lloyd_iters)
        idx = np.empty(n_runs, dtype=np.int64)
        d2 = assign(x, ct, idx)
        c = ct.T
        centers[t] = c
        cells[:, t] = idx
        distortion[t] = d2.mean()
        grids.append(_cell_means(x_all[:, t], idx, c, scales[t]))
    weights = np.stack([np.bincount(cells[:, t], minlength=m) for t in range(n_times)]) / n_runs
    chain = QuantizedChain(
        grids=grids,
        weights=weights,
        transitions=[],
        distortion=distortion,
        scales=scales,
        cell_of_sample=cells,
        samples=x_all,
        centers=centers,
        transition_matrix=f,
    )
    chain.transitions = [_count_transitions(chain, t, t + 1) for t in range(n_times - 1)]
    return chain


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


def _count_transitions(chain: QuantizedChain, t0: int, t1: int) -> np.ndarray:
    """Row-normalised counts of (cell at t0, cell at t1) pairs; empty rows as documented."""
    m = chain.weights.shape[1]
    i, j = chain.cell_of_sample[:, t0], chain.cell_of_sample[:, t1]
    counts = np.bincount(i.astype(np.int64) * m + j, minlength=m * m).reshape(m, m).astype(float)
    totals = counts.sum(axis=1)
    out = counts / np.maximum(totals, 1.0)[:, None]
    empty = np.flatnonzero(totals == 0)
    if empty.size:
        start = chain.grids[t0][empty]
        if chain.transition_matrix is not None:
            start = start @ np.linalg.matrix_power(chain.transition_matrix, t1 - t0).T
        out[empty, chain.nearest(t1, start)] = 1.0
    return out
