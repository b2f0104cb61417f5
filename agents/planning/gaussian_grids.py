"""Optimal quadratic quantizers of Gaussian laws: exact in 1-D, learnt on fresh draws in d >= 2.

The grids of ``QuantizerConfig(method="gaussian")``: each time's law of the planner's target
chain is Gaussian, so its quantizer can be built from the law instead of from the ``NR``
simulated trajectories (no sampling noise, no over-fitting). :func:`standard_normal_grid` is
cached per ``(d, M)``; :func:`gaussian_centers` maps it for an isotropic law and learns an
anisotropic one on fresh draws (the mapped grid is far from optimal there: docs/benchmarks.md).

Distortion here is ``E |X - q(X)|^2`` (summed over coordinates, not per coordinate).
"""

from __future__ import annotations

import os
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from agents.planning.normal_1d import normal_quantizer_1d
from agents.planning.vq_kernels import assign, clvq_pass, lloyd_step
from bot_env.paths import cache_dir
from bot_env.validation import as_float, as_int

__all__ = [
    "STANDARD_EFFORT",
    "GridCacheWarning",
    "LearnEffort",
    "StandardEffort",
    "forget_standard_grid",
    "gaussian_centers",
    "learn_gaussian_grid",
    "standard_normal_grid",
]

#: bump when :data:`STANDARD_EFFORT` or the learning changes: old disk entries are then ignored
GRID_VERSION = 1


class GridCacheWarning(UserWarning):
    """A standard grid could not be written to (or read from) the disk cache."""


@dataclass(frozen=True)
class LearnEffort:
    """How hard :func:`learn_gaussian_grid` works.

    Attributes
    ----------
    clvq_samples : int
        Length of the CLVQ stream of fresh draws, >= 0.
    gamma_scale : float
        ``A = gamma_scale * M`` in the CLVQ step ``gamma_n = A / (A + n)``, > 0.
    lloyd_iters : int
        Lloyd passes after CLVQ, each on a fresh batch, >= 0.
    lloyd_samples : int
        Size of each fresh Lloyd batch, >= 1.
    average_last : int
        The grid returned is the mean of those after the last ``average_last`` passes
        (Polyak averaging of the batch noise), 0..lloyd_iters.
    """

    clvq_samples: int
    gamma_scale: float = 10.0
    lloyd_iters: int = 3
    lloyd_samples: int = 200_000
    average_last: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "clvq_samples", as_int(self.clvq_samples, "clvq_samples", ge=0))
        object.__setattr__(self, "gamma_scale", as_float(self.gamma_scale, "gamma_scale", gt=0))
        object.__setattr__(self, "lloyd_iters", as_int(self.lloyd_iters, "lloyd_iters", ge=0))
        object.__setattr__(self, "lloyd_samples", as_int(self.lloyd_samples, "lloyd_samples", ge=1))
        object.__setattr__(
            self,
            "average_last",
            as_int(self.average_last, "average_last", ge=0, le=self.lloyd_iters),
        )


_CHUNK = 250_000  # fresh draws are generated and consumed in chunks of this many rows


def _kmeans_pp(x: np.ndarray, m: int, rng: np.random.Generator) -> np.ndarray:
    """k-means++ seeding: ``m`` rows of ``x`` (n, d), each drawn with probability ∝ D^2."""
    n = x.shape[0]
    picked = np.empty(m, dtype=np.int64)
    picked[0] = rng.integers(n)
    d2 = ((x - x[picked[0]]) ** 2).sum(axis=1)
    for j in range(1, m):
        total = d2.sum()
        if total <= 0:  # fewer distinct rows than m: repeat
            picked[j:] = picked[rng.integers(0, j, m - j)]
            break
        picked[j] = min(int(np.searchsorted(np.cumsum(d2), rng.random() * total)), n - 1)
        d2 = np.minimum(d2, ((x - x[picked[j]]) ** 2).sum(axis=1))
    return x[picked].copy()


def learn_gaussian_grid(
    std: np.ndarray,
    m: int,
    effort: LearnEffort,
    rng: np.random.Generator,
    *,
    start: np.ndarray | None = None,
) -> np.ndarray:
    """An ``m``-point quantizer (m, r) of ``N(0, diag(std^2))`` learnt on fresh draws.

    k-means++ on ``20 m`` draws, then CLVQ and Lloyd passes as ``effort`` says. No sample is
    used twice, so the grid does not over-fit a sample.

    Parameters
    ----------
    std : np.ndarray, shape (r,)
        Standard deviations of the axes (same unit as the returned grid), > 0.
    m : int
        Grid size.
    effort : LearnEffort
    rng : np.random.Generator
        Source of every draw.
    start : np.ndarray, shape (m, r), optional
        Start from this grid instead of k-means++ (e.g. to polish it with Lloyd passes only).
    """
    std = np.asarray(std, dtype=float)
    r = std.size

    def draw(n: int) -> np.ndarray:
        return rng.standard_normal((n, r)) * std

    first = _kmeans_pp(draw(20 * m), m, rng) if start is None else np.asarray(start, dtype=float)
    ct = np.ascontiguousarray(first.T)
    a = effort.gamma_scale * m
    done = 0
    while done < effort.clvq_samples:
        n = min(_CHUNK, effort.clvq_samples - done)
        clvq_pass(draw(n), ct, a, float(done))
        done += n
    avg = np.zeros_like(ct)
    for it in range(effort.lloyd_iters):
        lloyd_step(draw(effort.lloyd_samples), ct)
        if it >= effort.lloyd_iters - effort.average_last:
            avg += ct
    if effort.average_last:
        ct = avg / effort.average_last
    return np.ascontiguousarray(ct.T)


_memory: dict[tuple[int, int], np.ndarray] = {}


@dataclass(frozen=True)
class StandardEffort:
    """How the cached standard grids of ``N(0, I_d)``, ``d >= 2``, are learnt.

    ``restarts`` runs of :func:`learn_gaussian_grid` (``clvq_per_point * M`` CLVQ draws,
    ``explore_iters`` Lloyd passes); the best on ``validation`` common fresh draws (in low
    dimension Lloyd's local optima differ by up to ~1%) gets ``polish_iters`` more passes, the
    last ``average_last`` averaged. Lloyd batches: ``max(batch_per_point * M, min_batch)``.
    """

    restarts: int = 4
    clvq_per_point: int = 5_000
    explore_iters: int = 30
    polish_iters: int = 300
    average_last: int = 50
    batch_per_point: int = 400
    min_batch: int = 20_000
    validation: int = 200_000


#: the effort of the cached standard grids (:class:`StandardEffort` defaults)
STANDARD_EFFORT = StandardEffort()


def _compute_standard(d: int, m: int, effort: StandardEffort | None = None) -> np.ndarray:
    """Build the standard grid (see :class:`StandardEffort`); seeded by ``(d, m)``."""
    if d == 1:
        return normal_quantizer_1d(m).points[:, None]
    effort = STANDARD_EFFORT if effort is None else effort
    batch = max(effort.batch_per_point * m, effort.min_batch)
    explore = LearnEffort(
        clvq_samples=effort.clvq_per_point * m,
        lloyd_iters=effort.explore_iters,
        lloyd_samples=batch,
    )
    polish = LearnEffort(
        clvq_samples=0,
        lloyd_iters=effort.polish_iters,
        lloyd_samples=batch,
        average_last=min(effort.average_last, effort.polish_iters),
    )
    rng = np.random.default_rng([GRID_VERSION, d, m])
    valid = rng.standard_normal((effort.validation, d))
    best, best_d = None, np.inf
    for _ in range(max(effort.restarts, 1)):
        grid = learn_gaussian_grid(np.ones(d), m, explore, rng)
        idx = np.empty(valid.shape[0], dtype=np.int64)
        dist = float(assign(valid, np.ascontiguousarray(grid.T), idx).mean())  # distortion
        if dist < best_d:
            best, best_d = grid, dist
    return learn_gaussian_grid(np.ones(d), m, polish, rng, start=best)


def standard_normal_grid(d: int, m: int, *, disk_cache: bool = True) -> np.ndarray:
    """An optimised ``m``-point quantization grid of ``N(0, I_d)``.

    ``d = 1``: the exact optimum (:func:`normal_quantizer_1d`). ``d >= 2``: learnt once with
    :data:`STANDARD_EFFORT` (seeded by ``(d, m)``), then kept in memory and in
    ``$BOT_ENV_CACHE_DIR/quantization/normal_d{d}_m{m}_v{GRID_VERSION}.npy``; the first
    computation costs about ``5e-4 M^2`` s of one core, nearly independent of ``d``.

    Parameters
    ----------
    d : int
        Dimension, >= 1.
    m : int
        Grid size, >= 1.
    disk_cache : bool
        Read and write the disk cache (False: memory only).

    Returns
    -------
    np.ndarray, shape (m, d)
        Read-only (shared).

    Warns
    -----
    GridCacheWarning
        When the cache cannot be written, or holds an unreadable or malformed entry (which is
        then recomputed).
    """
    d, m = as_int(d, "d", ge=1), as_int(m, "m", ge=1)
    key = (d, m)
    if key in _memory:
        return _memory[key]
    grid = None
    path = cache_dir() / "quantization" / f"normal_d{d}_m{m}_v{GRID_VERSION}.npy"
    if disk_cache and d > 1 and path.is_file():
        try:
            loaded = np.load(path, allow_pickle=False)
            if loaded.shape == (m, d) and np.all(np.isfinite(loaded)):
                grid = np.asarray(loaded, dtype=float)
            else:
                warnings.warn(f"{path}: malformed grid, recomputed", GridCacheWarning, stacklevel=2)
        except (OSError, ValueError) as err:
            warnings.warn(f"{path}: unreadable ({err}), recomputed", GridCacheWarning, stacklevel=2)
    if grid is None:
        grid = _compute_standard(d, m)
        if disk_cache and d > 1:
            _write_atomic(path, grid)
    grid.setflags(write=False)
    _memory[key] = grid
    return grid


def forget_standard_grid(d: int, m: int) -> None:
    """Drop the in-memory copy of the ``(d, m)`` standard grid (e.g. to time its construction)."""
    _memory.pop((as_int(d, "d", ge=1), as_int(m, "m", ge=1)), None)


def _write_atomic(path: Path, grid: np.ndarray) -> None:
    """Write ``grid`` to ``path`` atomically (a temporary file, ``os.replace``); warn on failure."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.stem, suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                np.save(fh, grid, allow_pickle=False)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    except OSError as err:
        warnings.warn(
            f"could not cache the grid in {path} ({err}); kept in memory",
            GridCacheWarning,
            stacklevel=3,
        )


def gaussian_centers(
    mean: np.ndarray,
    cov: np.ndarray,
    m: int,
    rng: np.random.Generator,
    *,
    isotropy_tol: float,
    effort: LearnEffort,
    rank_tol: float = 1e-9,
) -> np.ndarray:
    """An ``m``-point quantizer (m, d) of ``N(mean, cov)`` in the Euclidean metric.

    In the eigenbasis ``cov = U diag(lam) U^T`` (``lam`` decreasing), the axes with
    ``lam <= rank_tol * lam_max`` carry no mass and are dropped (``r`` axes remain); the grid
    ``y`` of ``N(0, diag(lam_r))`` is then

    * ``r = 0``: all points at the mean;
    * ``r = 1``, or ``lam_max / lam_min <= 1 + isotropy_tol``: the standard grid mapped,
      ``sqrt(lam) * g`` with ``g = standard_normal_grid(r, m)`` (no draws);
    * otherwise: :func:`learn_gaussian_grid` ``(sqrt(lam_r), m, effort, rng)``;

    and the centres are ``mean + y U_r^T``.

    Parameters
    ----------
    mean : np.ndarray, shape (d,)
    cov : np.ndarray, shape (d, d)
        Symmetric positive semi-definite.
    m : int
        Grid size.
    rng : np.random.Generator
        Draws of the learnt case (not used otherwise).
    isotropy_tol : float
        Relative eigenvalue spread treated as isotropic, >= 0.
    effort : LearnEffort
        The learnt case's effort.
    rank_tol : float
        Relative eigenvalue below which an axis is degenerate.
    """
    mean = np.asarray(mean, dtype=float)
    lam, vecs = np.linalg.eigh(0.5 * (cov + cov.T))
    lam, vecs = lam[::-1], vecs[:, ::-1]
    top = lam[0] if lam.size else 0.0
    keep = lam > rank_tol * top if top > 0 else np.zeros(lam.size, dtype=bool)
    r = int(keep.sum())
    if r == 0:
        return np.tile(mean, (m, 1))
    lam_r, u_r = lam[:r], vecs[:, :r]
    std = np.sqrt(lam_r)
    if r == 1 or lam_r[0] <= (1.0 + isotropy_tol) * lam_r[-1]:
        y = standard_normal_grid(r, m) * std
    else:
        y = learn_gaussian_grid(std, m, effort, rng)
    return mean + y @ u_r.T
