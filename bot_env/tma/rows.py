"""The filter bank's bookkeeping of many filters in one numba call each, in place.

Accepting new states, the re-initialisation window and the divergence test's window: in Python
or numpy they would cost more than the UKF itself.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def store_rows(rows, x_new, p_new, x, p, good_x, good_p):
    """``x[rows] = good_x[rows] = x_new`` and likewise for the covariances (in place)."""
    n = x.shape[1]
    for j in range(rows.shape[0]):
        f = rows[j]
        for a in range(n):
            x[f, a] = x_new[j, a]
            good_x[f, a] = x_new[j, a]
            for b in range(n):
                p[f, a, b] = p_new[j, a, b]
                good_p[f, a, b] = p_new[j, a, b]


@njit(cache=True)
def remember_rows(rows, z, carrier, step_index, buf_z, buf_c, buf_k, n_buf):
    """Push each filter's measurement (m, 2) and carrier (m, 4) into its window (oldest out)."""
    b = buf_k.shape[1]
    for j in range(rows.shape[0]):
        f = rows[j]
        for i in range(b - 1):
            buf_z[f, i, 0] = buf_z[f, i + 1, 0]
            buf_z[f, i, 1] = buf_z[f, i + 1, 1]
            for c in range(4):
                buf_c[f, i, c] = buf_c[f, i + 1, c]
            buf_k[f, i] = buf_k[f, i + 1]
        buf_z[f, b - 1, 0] = z[j, 0]
        buf_z[f, b - 1, 1] = z[j, 1]
        for c in range(4):
            buf_c[f, b - 1, c] = carrier[j, c]
        buf_k[f, b - 1] = step_index[f]
        n_buf[f] = min(n_buf[f] + 1, b)


@njit(cache=True)
def divergence_rows(rows, nis, window, n_nis, threshold):
    """Add each update's NIS to its window; True where the window sum exceeds ``threshold``.

    A non-finite NIS is left out; a filter is tested once its window is full since the track
    (re)started (``n_nis`` counts the updates). ``window`` (M, W), W > 0.
    """
    w = window.shape[1]
    fired = np.zeros(rows.shape[0], dtype=np.bool_)
    for j in range(rows.shape[0]):
        if not math.isfinite(nis[j]):
            continue
        f = rows[j]
        for i in range(w - 1):
            window[f, i] = window[f, i + 1]
        window[f, w - 1] = nis[j]
        n_nis[f] += 1
        total = 0.0
        for i in range(w):  # oldest first
            total += window[f, i]
        fired[j] = n_nis[f] >= w and total > threshold
    return fired


__all__ = ["divergence_rows", "remember_rows", "store_rows"]
