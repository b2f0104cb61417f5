"""The optimal quadratic quantizer of ``N(0, 1)``, exact to machine precision.

:func:`normal_quantizer_1d` solves the centroid (Lloyd-Max) conditions by Newton's method (the
optimum is unique for a log-concave density); :func:`normal_distortion_1d` is the exact
distortion of any 1-D grid. The standard grids of :mod:`agents.planning.gaussian_grids` use it
for ``d = 1`` (and so for every law of rank 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_banded
from scipy.special import ndtr, ndtri

from bot_env.validation import as_int

__all__ = ["NormalQuantizer1D", "normal_distortion_1d", "normal_quantizer_1d"]

_INV_SQRT_2PI = 1.0 / math.sqrt(2.0 * math.pi)
#: ``F(x) = x - c(x)`` and the cells' edges, probabilities and first moments
_Residual = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


@dataclass(frozen=True)
class NormalQuantizer1D:
    """The optimal ``M``-point quantizer of ``N(0, 1)``.

    Attributes
    ----------
    points : np.ndarray, shape (M,)
        Increasing, symmetric about 0.
    weights : np.ndarray, shape (M,)
        ``P(X in cell i)`` of the Voronoi cells (midpoint boundaries).
    distortion : float
        ``E (X - q(X))^2``.
    residual : float
        ``max_i |x_i - E[X | X in cell i]|`` at the returned points.
    iterations : int
        Newton iterations taken.
    """

    points: np.ndarray
    weights: np.ndarray
    distortion: float
    residual: float
    iterations: int


def _pdf(x: np.ndarray) -> np.ndarray:
    """Standard normal density; 0 at +-inf."""
    with np.errstate(over="ignore"):
        return _INV_SQRT_2PI * np.exp(-0.5 * x * x)


def _cell_moments(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Voronoi cells of sorted ``points`` (M,) under N(0, 1): edges (M + 1,), P, E[X; C], E[X^2; C].

    The probabilities are CDF differences on the side of 0 where they do not cancel.
    """
    edges = np.concatenate([[-np.inf], 0.5 * (points[1:] + points[:-1]), [np.inf]])
    a, b = edges[:-1], edges[1:]
    upper = a > 0
    prob = np.where(upper, ndtr(-a) - ndtr(-b), ndtr(b) - ndtr(a))
    pa, pb = _pdf(a), _pdf(b)
    first = pa - pb
    # b phi(b) -> 0 at the infinite edges
    apa = np.where(np.isfinite(a), a, 0.0) * pa
    bpb = np.where(np.isfinite(b), b, 0.0) * pb
    second = prob + apa - bpb
    return edges, prob, first, second


def normal_distortion_1d(points: np.ndarray) -> float:
    """Exact distortion ``E (X - q(X))^2`` of a grid for ``X ~ N(0, 1)`` (closed form).

    Parameters
    ----------
    points : np.ndarray, shape (M,)
        Any distinct points (sorted here); each quantizes its Voronoi cell.
    """
    x = np.sort(np.asarray(points, dtype=float).ravel())
    _, prob, first, second = _cell_moments(x)
    return float(np.sum(second - 2.0 * x * first + x * x * prob))


def normal_quantizer_1d(m: int, *, tol: float = 1e-13, max_iter: int = 100) -> NormalQuantizer1D:
    """The optimal ``m``-point quantizer of ``N(0, 1)`` by Newton on the centroid conditions.

    Solves ``x_i = E[X | X in C_i(x)]`` (the Lloyd-Max fixed point, unique for the normal law)
    from the asymptotically optimal start ``sqrt(3) Phi^{-1}((i - 1/2) / m)`` (point density
    proportional to ``phi^{1/3}``). With ``c_i = (phi(a_i) - phi(b_i)) / P_i`` on the cell
    ``[a_i, b_i]``, ``dc_i / db_i = phi(b_i) (b_i - c_i) / P_i`` and
    ``dc_i / da_i = phi(a_i) (c_i - a_i) / P_i``; the edges are midpoints, so the Jacobian is
    tridiagonal. Steps are halved until the points stay ordered and the residual decreases;
    the iteration stops at ``tol`` or at the rounding floor (about ``1e-13`` for ``m = 500``).

    Parameters
    ----------
    m : int
        Number of points, >= 1.
    tol : float
        Stop when ``max |x - c(x)| < tol`` (absolute, in units of the standard deviation).
    max_iter : int
        Newton iterations at most.

    Raises
    ------
    RuntimeError
        If the residual ends above ``1e-9``.
    """
    m = as_int(m, "m", ge=1)
    if m == 1:
        return NormalQuantizer1D(np.zeros(1), np.ones(1), 1.0, 0.0, 0)
    x, it = _newton_solve(math.sqrt(3.0) * ndtri((np.arange(m) + 0.5) / m), tol, max_iter)
    x = 0.5 * (x - x[::-1])  # exact symmetry (the optimum is symmetric)
    f, _, prob, _ = _centroid_residual(x)
    res = float(np.max(np.abs(f)))
    if res > 1e-9:
        raise RuntimeError(f"normal_quantizer_1d(m={m}): residual {res:.3g} after {it} iterations")
    return NormalQuantizer1D(x, prob, normal_distortion_1d(x), res, it)


def _centroid_residual(points: np.ndarray) -> _Residual:
    """``F(x) = x - c(x)`` of sorted ``points``, and their cells' edges, ``P`` and ``E[X; C]``."""
    edges, prob, first, _ = _cell_moments(points)
    return points - first / prob, edges, prob, first


def _newton_solve(x: np.ndarray, tol: float, max_iter: int) -> tuple[np.ndarray, int]:
    """Damped Newton on ``F(x) = 0`` from ``x``: the points reached and the iterations taken."""
    f, edges, prob, first = _centroid_residual(x)
    norm = float(np.max(np.abs(f)))
    it = 0
    while norm >= tol and it < max_iter:
        it += 1
        found = _halved_step(x, _newton_direction(f, edges, prob, first), norm)
        if found is None:  # rounding floor reached
            break
        x, (f, edges, prob, first), norm = found
    return x, it


def _newton_direction(
    f: np.ndarray, edges: np.ndarray, prob: np.ndarray, first: np.ndarray
) -> np.ndarray:
    """Newton's step for ``F(x) = 0``: the solution of the tridiagonal ``J step = -F``."""
    c = first / prob
    a = np.where(np.isfinite(edges[:-1]), edges[:-1], 0.0)
    b = np.where(np.isfinite(edges[1:]), edges[1:], 0.0)
    alpha = _pdf(edges[:-1]) * (c - a) / prob  # d c_i / d a_i (0 at a = -inf)
    beta = _pdf(edges[1:]) * (b - c) / prob  # d c_i / d b_i (0 at b = +inf)
    banded = np.zeros((3, f.size))
    banded[0, 1:] = -0.5 * beta[:-1]  # super-diagonal: d F_i / d x_{i+1}
    banded[1] = 1.0 - 0.5 * (alpha + beta)
    banded[2, :-1] = -0.5 * alpha[1:]  # sub-diagonal: d F_i / d x_{i-1}
    return solve_banded((1, 1), banded, -f)


def _halved_step(
    x: np.ndarray, step: np.ndarray, norm: float
) -> tuple[np.ndarray, _Residual, float] | None:
    """The first of ``x + step``, ``x + step / 2``, ... (to 1e-6) ordered and below ``norm``."""
    t = 1.0
    while t >= 1e-6:
        trial = x + t * step
        if np.all(np.diff(trial) > 0):
            residual = _centroid_residual(trial)
            norm_trial = float(np.max(np.abs(residual[0])))
            if norm_trial < norm:
                return trial, residual, norm_trial
        t *= 0.5
    return None
