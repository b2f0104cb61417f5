"""The simulator's per-step bookkeeping for many episodes, one numba call each.

The loop over the episodes and the indexing of the simulator's arrays around physics that
lives elsewhere (:func:`bot_env.models.carrier.inside_limits`, :mod:`bot_env.acoustics.
kernels`); each episode is computed apart from the others (docs/architecture.md).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from bot_env.acoustics.kernels import hide_factor, state_losses_kernel
from bot_env.models.carrier import inside_limits


@njit(cache=True)
def advance_rows(rows, requested, mask, offsets, dist, nominal, t, carrier, carrier_prev):
    """Apply one move per episode: ``p_{t+1} = (p_t + d_t) + a``; returns the moves applied.

    An action outside the episode's mask is replaced by the allowed move nearest to it
    (``dist``: the lattice's (A, A) distances; ties to the lowest index, as
    :meth:`bot_env.models.carrier.ActionLattice.nearest_feasible`). Advances ``t`` by one.
    """
    applied = np.empty(rows.shape[0], dtype=np.int64)
    for j in range(rows.shape[0]):
        i = rows[j]
        a = requested[j]
        if not mask[i, a]:
            best, best_d = -1, math.inf
            for b in range(mask.shape[1]):
                if mask[i, b] and dist[a, b] < best_d:
                    best, best_d = b, dist[a, b]
            a = best
        applied[j] = a
        tt = t[i]
        for c in range(3):
            here = carrier[i, c]
            carrier_prev[i, c] = here
            carrier[i, c] = (here + nominal[tt, c]) + offsets[a, c]
        t[i] = tt + 1
    return applied


@njit(cache=True)
def mask_rows(rows, carrier, t, nominal, offsets, lo, hi, mask, none):
    """The feasible moves, ``(p + d_t) + a`` inside the limits, in place; ``none`` where none is."""
    last = nominal.shape[0] - 1
    for j in range(rows.shape[0]):
        i = rows[j]
        tt = min(t[i], last)
        anything = False
        for a in range(offsets.shape[0]):
            x = (carrier[i, 0] + nominal[tt, 0]) + offsets[a, 0]
            y = (carrier[i, 1] + nominal[tt, 1]) + offsets[a, 1]
            z = (carrier[i, 2] + nominal[tt, 2]) + offsets[a, 2]
            ok = inside_limits(x, y, z, lo, hi)
            mask[i, a] = ok
            anything = anything or ok
        none[i] = not anything


@njit(cache=True)
def velocity_rows(rows, t, carrier, carrier_prev, first, dt):
    """Carrier velocities (n, 2) (m/s): the last move over ``dt`` (``first / dt`` at time 0)."""
    out = np.empty((rows.shape[0], 2))
    for j in range(rows.shape[0]):
        i = rows[j]
        for c in range(2):
            if t[i] == 0:
                out[j, c] = first[c] / dt
            else:
                out[j, c] = (carrier[i, c] - carrier_prev[i, c]) / dt
    return out


@njit(cache=True)
def losses_rows(
    rows, t, carrier, targets, cw_values, cs_values, grid, cw_alpha, cs_alpha, weights, hide
):
    """:func:`~bot_env.acoustics.kernels.state_losses_kernel` of the episodes now, hide factors."""
    n, k_n = rows.shape[0], targets.shape[2]
    here = np.empty((n, 3))
    target_xy = np.empty((n, k_n, 2))
    for j in range(n):
        i = rows[j]
        for c in range(3):
            here[j, c] = carrier[i, c]
        for k in range(k_n):
            target_xy[j, k, 0] = targets[i, t[i], k, 0]
            target_xy[j, k, 1] = targets[i, t[i], k, 2]
    cw, cs, cost, finite = state_losses_kernel(
        here, target_xy, cw_values, cs_values, grid, cw_alpha, cs_alpha, weights, hide
    )
    factor = np.ones((n, k_n))
    if hide[0] > 0.0:
        for j in range(n):
            for k in range(k_n):
                factor[j, k] = hide_factor(cs[j, k], hide)
    return cw, cs, factor, cost, finite


@njit(cache=True)
def clip_rows(values, low, high):
    """``values`` (n, d) as float32 clipped to ``[low, high]`` (d,), and which columns were out."""
    n, d = values.shape[0], values.shape[1]
    out = np.empty((n, d), dtype=np.float32)
    bad = np.zeros(d, dtype=np.bool_)
    for i in range(n):
        for c in range(d):
            v = np.float32(values[i, c])
            w = min(max(v, low[c]), high[c])
            if w != v:
                bad[c] = True
            out[i, c] = w
    return out, bad


@njit(cache=True)
def estimates_rows(rows, initialized, mean, cov):
    """The TMA's estimates of the episodes ``rows`` as the belief and as the info gives them.

    From the bank's ``initialized`` (N, K), ``mean`` (N, K, 5) and ``cov`` (N, K, 5, 5): the
    belief (n, K, 4), (n, K, 4, 4) (zeros and the identity without a track), ``known`` (n, K),
    and the estimates with f0, (n, K, 5), (n, K, 5, 5) (NaN without a track).
    """
    n, k_n, d = rows.shape[0], mean.shape[1], mean.shape[2]
    mean4 = np.zeros((n, k_n, 4))
    cov4 = np.zeros((n, k_n, 4, 4))
    known = np.zeros((n, k_n), dtype=np.bool_)
    mean5 = np.full((n, k_n, d), np.nan)
    cov5 = np.full((n, k_n, d, d), np.nan)
    for j in range(n):
        i = rows[j]
        for k in range(k_n):
            if not initialized[i, k]:
                for a in range(4):
                    cov4[j, k, a, a] = 1.0
                continue
            known[j, k] = True
            mean5[j, k] = mean[i, k]
            cov5[j, k] = cov[i, k]
            mean4[j, k] = mean[i, k, :4]
            cov4[j, k] = cov[i, k, :4, :4]
    return mean4, cov4, known, mean5, cov5


__all__ = [
    "advance_rows",
    "clip_rows",
    "estimates_rows",
    "losses_rows",
    "mask_rows",
    "velocity_rows",
]
