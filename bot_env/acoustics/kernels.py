"""A numba kernel for the planner's bulk cost evaluation.

Every carrier position against every target state.

Why a hand-written kernel: building a planning window needs the stage cost of 10^6-10^7
(position, target) pairs; numpy's :meth:`TLField.tl` runs at 3-8 million points/s and
allocates several temporaries per pair, while this fused loop (range, two bilinear lookups
per target, the cost combination; the ranges computed once per horizontal point of a box)
runs at over 10^8 pairs/s on a planning box. It implements exactly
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
def _corner_lerp(values, k, iz, tz, ir, tr):
    """The bilinear step of :func:`_bilinear` from its cell indices and fractions."""
    a = values[k, iz, ir]
    b = values[k, iz, ir + 1]
    c = values[k, iz + 1, ir]
    d = values[k, iz + 1, ir + 1]
    top = a + tr * (b - a)
    return top + tz * (c + tr * (d - c) - top)


@njit(cache=True)
def _range_terms(cx, cy, target_xy, grid, nr, cw_alpha, cs_alpha, ir, tr, beyond, cw_x, cs_x):
    """Fill, per (target state s, target k), the range part of :func:`_bilinear`.

    For a carrier at horizontal (cx, cy): the range cell ``ir[s, k]``, its fraction
    ``tr[s, k]``, whether the range is beyond the field (``beyond``) and then the spreading +
    absorption terms ``cw_x``/``cs_x`` that :func:`_bilinear` adds. The same operations in the
    same order as :func:`_bilinear`, so the lookups built from them are the same floats.
    """
    dr, max_range = grid[0], grid[2]
    for s in range(target_xy.shape[0]):
        for k in range(target_xy.shape[1]):
            r = math.hypot(target_xy[s, k, 0] - cx, target_xy[s, k, 1] - cy)
            fr = min(r, max_range) / dr
            i = min(int(fr), nr - 2)
            ir[s, k] = i
            tr[s, k] = fr - i
            beyond[s, k] = r > max_range
            if r > max_range:
                spread = 10.0 * math.log10(r / max_range)
                cw_x[s, k] = spread + cw_alpha[k] * (r - max_range)
                cs_x[s, k] = spread + cs_alpha[k] * (r - max_range)


@njit(cache=True, inline="always")
def _cached_pair_cost(s, iz, tz, ir, tr, beyond, cw_x, cs_x, cw_values, cs_values, weights, hide):
    """The stage cost against target state ``s`` from its range terms and a depth cell.

    Per target k: the C^W lookup (and with the hide factor the C^S lookup and the factor),
    weighted by ``weights[k]`` and summed: :class:`bot_env.costs.CostConfig`'s cost.
    """
    total = 0.0
    for k in range(ir.shape[1]):
        cw = _corner_lerp(cw_values, k, iz, tz, ir[s, k], tr[s, k])
        if beyond[s, k]:
            cw += cw_x[s, k]
        if hide[0] > 0.0:
            cs = _corner_lerp(cs_values, k, iz, tz, ir[s, k], tr[s, k])
            if beyond[s, k]:
                cs += cs_x[s, k]
            f = min(1.0, max(hide[1], 1.0 + hide[3] * (cs - hide[2])))
            total += weights[k] * cw * f
        else:
            total += weights[k] * cw
    return total


@njit(cache=True)
def _pair_cost_rows(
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
    summed,
):
    """The loop behind both kernels: the cost of every (position, target state) pair.

    Why not :func:`_bilinear` per pair: a planning window's positions come as boxes whose
    depth axis is the fastest (consecutive positions share their horizontal point), and the
    range to every target state - a hypot, a division and the cell search - depends only on
    the horizontal point. It is computed once per run of equal (x, y) and reused for every
    depth, which makes the kernel several times faster on a box (``benchmarks/planner.py
    --part defaults``) and gives the same floats (``tests/bot_env/test_world.py``). Any order
    of positions is correct; only the speed-up needs the runs.

    ``summed``: return ``out[p, groups[s]] += cost`` (P, n_groups), else ``out[p, s]`` (P, S).
    """
    n_p = positions.shape[0]
    n_s, n_k = target_xy.shape[0], target_xy.shape[1]
    nz, nr = cw_values.shape[1], cw_values.shape[2]
    dz, max_depth = grid[1], grid[3]
    out = np.zeros((n_p, n_groups)) if summed else np.empty((n_p, n_s))
    ir = np.empty((n_s, n_k), dtype=np.int64)
    tr = np.empty((n_s, n_k))
    beyond = np.zeros((n_s, n_k), dtype=np.bool_)
    cw_x = np.zeros((n_s, n_k))
    cs_x = np.zeros((n_s, n_k))
    px, py = np.nan, np.nan
    for p in range(n_p):
        cx, cy, cz = positions[p, 0], positions[p, 1], positions[p, 2]
        if not (cx == px and cy == py):  # a new horizontal point: its ranges to every state
            _range_terms(
                cx, cy, target_xy, grid, nr, cw_alpha, cs_alpha, ir, tr, beyond, cw_x, cs_x
            )
            px, py = cx, cy
        fz = min(max(cz, 0.0), max_depth) / dz
        iz = min(int(fz), nz - 2)
        tz = fz - iz
        for s in range(n_s):
            c = _cached_pair_cost(
                s, iz, tz, ir, tr, beyond, cw_x, cs_x, cw_values, cs_values, weights, hide
            )
            if summed:
                out[p, groups[s]] += c
            else:
                out[p, s] = c
    return out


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
    groups = np.zeros(1, dtype=np.int64)
    return _pair_cost_rows(
        positions,
        target_xy,
        groups,
        0,
        cw_values,
        cs_values,
        grid,
        cw_alpha,
        cs_alpha,
        weights,
        hide,
        False,
    )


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
    return _pair_cost_rows(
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
        True,
    )
