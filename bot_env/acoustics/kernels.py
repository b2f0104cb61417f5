"""A numba kernel for the planner's bulk cost evaluation.

Every carrier position against every target state.

Why a hand-written kernel: building a planning window needs the stage cost of 10^6-10^7
(position, target) pairs; numpy's :meth:`TLField.tl` runs at 3-8 million points/s and
allocates several temporaries per pair, while this fused loop (range, two bilinear lookups
per target, the cost combination) runs at tens of millions of pairs/s. It implements exactly
the lookup rule of :meth:`TLField.tl` and the costs of :class:`bot_env.costs.CostConfig`;
``tests/bot_env/test_world.py`` proves it equal to them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _bilinear(values, k, r, z, dr, dz, max_range, max_depth, alpha):
    nz = values.shape[1]
    nr = values.shape[2]
    rr = min(r, max_range)
    zz = min(max(z, 0.0), max_depth)
    fr = rr / dr
    fz = zz / dz
    ir = min(int(fr), nr - 2)
    iz = min(int(fz), nz - 2)
    tr = fr - ir
    tz = fz - iz
    a = values[k, iz, ir]
    b = values[k, iz, ir + 1]
    c = values[k, iz + 1, ir]
    d = values[k, iz + 1, ir + 1]
    top = a + tr * (b - a)
    out = top + tz * (c + tr * (d - c) - top)
    if r > max_range:
        out += 10.0 * math.log10(r / max_range) + alpha[k] * (r - max_range)
    return out


@njit(cache=True, inline="always")
def _pair_cost(
    cx, cy, cz, target_xy, s, cw_values, cs_values, grid, cw_alpha, cs_alpha, weights, hide
):
    """The stage cost of carrier (cx, cy, cz) against target state ``s`` of ``target_xy``."""
    dr, dz, max_range, max_depth = grid[0], grid[1], grid[2], grid[3]
    total = 0.0
    for k in range(target_xy.shape[1]):
        r = math.hypot(target_xy[s, k, 0] - cx, target_xy[s, k, 1] - cy)
        cw = _bilinear(cw_values, k, r, cz, dr, dz, max_range, max_depth, cw_alpha)
        if hide[0] > 0.0:
            cs = _bilinear(cs_values, k, r, cz, dr, dz, max_range, max_depth, cs_alpha)
            f = min(1.0, max(hide[1], 1.0 + hide[3] * (cs - hide[2])))
            total += weights[k] * cw * f
        else:
            total += weights[k] * cw
    return total


@njit(cache=True)
def pair_costs_kernel(
    positions, target_xy, cw_values, cs_values, grid, cw_alpha, cs_alpha, weights, hide
):
    """Stage cost of every (position, target state) pair.

    Parameters
    ----------
    positions : float64 (P, 3)
        Carrier positions (m).
    target_xy : float64 (S, K, 2)
        Target horizontal positions (m).
    cw_values, cs_values : float64 (K, Z, R)
        C^W and C^S fields of each target on a common regular grid.
    grid : float64 (4,)
        (range step, depth step, max range, max depth) of that grid (m).
    cw_alpha, cs_alpha : float64 (K,)
        Volume absorption of each field (dB/m), used beyond max range.
    weights : float64 (K,)
        Cost weights alpha_k.
    hide : float64 (4,)
        (use_hide 0/1, epsilon, low_db, slope) of the hide factor.

    Returns
    -------
    float64 (P, S)
    """
    n_p = positions.shape[0]
    n_s = target_xy.shape[0]
    out = np.empty((n_p, n_s))
    for p in range(n_p):
        cx, cy, cz = positions[p, 0], positions[p, 1], positions[p, 2]
        for s in range(n_s):
            out[p, s] = _pair_cost(
                cx,
                cy,
                cz,
                target_xy,
                s,
                cw_values,
                cs_values,
                grid,
                cw_alpha,
                cs_alpha,
                weights,
                hide,
            )
    return out


@njit(cache=True)
def pair_cost_group_sums_kernel(
    positions,
    target_xy,
    groups,
    n_groups,
    cw_values,
    cs_values,
    grid,
    cw_alpha,
    cs_alpha,
    weights,
    hide,
):
    """Per position, the sum of the stage costs of the target states of each group.

    ``out[p, g] = sum over s with groups[s] == g of cost(p, s)``, summed in the order of
    ``s``: the same floats as ``np.bincount`` over :func:`pair_costs_kernel`'s matrix, without
    building that (P, S) matrix.

    Parameters
    ----------
    groups : int64 (S,)
        Group (e.g. quantization cell) of each target state, in [0, n_groups).
    n_groups : int
        Number of groups G.

    Returns
    -------
    float64 (P, G)
    """
    n_p = positions.shape[0]
    n_s = target_xy.shape[0]
    out = np.zeros((n_p, n_groups))
    for p in range(n_p):
        cx, cy, cz = positions[p, 0], positions[p, 1], positions[p, 2]
        for s in range(n_s):
            out[p, groups[s]] += _pair_cost(
                cx,
                cy,
                cz,
                target_xy,
                s,
                cw_values,
                cs_values,
                grid,
                cw_alpha,
                cs_alpha,
                weights,
                hide,
            )
    return out
