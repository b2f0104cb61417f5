"""The simulator's per-step bookkeeping for many episodes, one numba call each.

The loop over the episodes and the indexing of the simulator's arrays around physics that
lives elsewhere (:func:`bot_env.models.carrier.inside_limits`, :mod:`bot_env.acoustics.
kernels`); each episode is computed apart from the others (docs/architecture.md).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from bot_env.acoustics.kernels import bilinear, cost_term, hide_factor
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
    """The next decision's feasible moves of each episode, in place; ``none`` where none is.

    A move is feasible when the end of the step, ``(p + d_t) + a``, is inside the limits.
    """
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
    """Carrier velocities (n, 2) (m/s): the last move over ``dt``.

    At time index 0, ``first / dt`` (``first``: the nominal course's first displacement).
    """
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
    """``C^W``, ``C^S``, the hide factor (n, K) and the cost (n,) of the episodes now.

    The lookup and cost of :func:`bot_env.acoustics.kernels.state_losses_kernel`; also False
    when a position is not finite.
    """
    n, k_n = rows.shape[0], targets.shape[2]
    dr, dz, max_range, max_depth = grid[0], grid[1], grid[2], grid[3]
    cw = np.empty((n, k_n))
    cs = np.empty((n, k_n))
    factor = np.ones((n, k_n))
    cost = np.empty(n)
    finite = True
    for j in range(n):
        i = rows[j]
        tt = t[i]
        cx, cy, z = carrier[i, 0], carrier[i, 1], carrier[i, 2]
        total = 0.0
        for k in range(k_n):
            r = math.hypot(targets[i, tt, k, 0] - cx, targets[i, tt, k, 2] - cy)
            if not (math.isfinite(r) and math.isfinite(z)):
                finite = False
                r, z = 0.0, 0.0
            w = bilinear(cw_values, k, r, z, dr, dz, max_range, max_depth, cw_alpha)
            s = bilinear(cs_values, k, r, z, dr, dz, max_range, max_depth, cs_alpha)
            cw[j, k] = w
            cs[j, k] = s
            if hide[0] > 0.0:
                factor[j, k] = hide_factor(s, hide)
            total += cost_term(weights[k], w, s, hide)
        cost[j] = total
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
            for a in range(d):
                mean5[j, k, a] = mean[i, k, a]
                for b in range(d):
                    cov5[j, k, a, b] = cov[i, k, a, b]
            for a in range(4):
                mean4[j, k, a] = mean[i, k, a]
                for b in range(4):
                    cov4[j, k, a, b] = cov[i, k, a, b]
    return mean4, cov4, known, mean5, cov5


__all__ = [
    "advance_rows",
    "clip_rows",
    "estimates_rows",
    "losses_rows",
    "mask_rows",
    "velocity_rows",
]
