"""The numba kernels of vector quantization: nearest centre, CLVQ and Lloyd passes, in place.

Centres are held transposed, ``ct`` of shape ``(d, M)``: the distance loop then runs over the
``M`` centres innermost (contiguous, vectorised), about 5x faster than a per-centre loop with
partial-distance early exit for ``d = 4..8``, ``M = 50..200``. Samples ``x`` are ``(n, d)``
float64 rows; assignments ``idx`` are int64 ``(n,)``; nearest-centre ties go to the lowest
index, as ``np.argmin``. Compiled on first call and cached on disk (about 1.3 s the first
time, 0.2 s per process afterwards).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["assign", "clvq_pass", "lloyd_pass", "lloyd_passes", "lloyd_step"]


@numba.njit(cache=True)
def _nearest_row(x: np.ndarray, i: int, ct: np.ndarray, buf: np.ndarray) -> tuple[int, float]:
    """Index and squared distance of the centre (column of ``ct``) nearest to ``x[i]``."""
    d, m = ct.shape
    for j in range(m):
        buf[j] = 0.0
    for k in range(d):
        xk = x[i, k]
        for j in range(m):
            diff = xk - ct[k, j]
            buf[j] += diff * diff
    best = 0
    bd = buf[0]
    for j in range(1, m):
        if buf[j] < bd:
            bd = buf[j]
            best = j
    return best, bd


@numba.njit(cache=True)
def assign(x: np.ndarray, ct: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Nearest centre (column of ``ct``, (d, M)) of every row of ``x`` (NR, d) into ``idx`` (NR,).

    Returns the squared distances (NR,). ``x`` and ``ct`` must be C-contiguous.
    """
    n = x.shape[0]
    d2 = np.empty(n)
    buf = np.empty(ct.shape[1])
    for i in range(n):
        j, s = _nearest_row(x, i, ct, buf)
        idx[i] = j
        d2[i] = s
    return d2


@numba.njit(cache=True)
def clvq_pass(x: np.ndarray, ct: np.ndarray, a: float, n0: float = 0.0) -> None:
    """One CLVQ pass over the rows of ``x`` (NR, d), updating the centres ``ct`` (d, M) in place.

    Sample ``n = n0 + 1, n0 + 2, ...`` moves its nearest centre by ``gamma_n = a / (a + n)``
    toward it; ``n0 > 0`` continues a stream of fresh draws.
    """
    d = x.shape[1]
    buf = np.empty(ct.shape[1])
    for i in range(x.shape[0]):
        j, _ = _nearest_row(x, i, ct, buf)
        g = a / (a + n0 + i + 1.0)
        for k in range(d):
            ct[k, j] -= g * (ct[k, j] - x[i, k])


@numba.njit(cache=True)
def lloyd_pass(x: np.ndarray, ct: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """One Lloyd pass: assign (into ``idx``), then move each non-empty centre to its cell mean.

    Returns the squared distances before the move.
    """
    d, m = ct.shape
    d2 = assign(x, ct, idx)
    sums = np.zeros((d, m))
    counts = np.zeros(m)
    for i in range(x.shape[0]):
        j = idx[i]
        counts[j] += 1.0
        for k in range(d):
            sums[k, j] += x[i, k]
    for j in range(m):
        if counts[j] > 0:
            for k in range(d):
                ct[k, j] = sums[k, j] / counts[j]
    return d2


@numba.njit(cache=True)
def lloyd_passes(x: np.ndarray, ct: np.ndarray, iters: int) -> None:
    """``iters`` Lloyd passes in place on the same samples ``x`` (:func:`lloyd_pass`)."""
    idx = np.empty(x.shape[0], dtype=np.int64)
    for _ in range(iters):
        lloyd_pass(x, ct, idx)


@numba.njit(cache=True)
def lloyd_step(x: np.ndarray, ct: np.ndarray) -> float:
    """One Lloyd pass on the batch ``x`` (n, d); the batch distortion before the move."""
    return lloyd_pass(x, ct, np.empty(x.shape[0], dtype=np.int64)).mean()
