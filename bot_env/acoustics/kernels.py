"""The TL lookup and the stage cost, written once as numba kernels, and their bulk forms.

One bilinear rule (:func:`bilinear`: the field's grid cell, clamped depth, cylindrical
spreading and absorption beyond the last range) and one cost combination (:func:`cost_term`:
``alpha_k C^W_k``, times the hide factor ``f(C^S_k)`` for detect-and-hide) serve
:meth:`bot_env.acoustics.field.TLField.tl` (:func:`tl_lookup`), the simulator's every step
(:func:`state_losses_kernel`), the planner's costs of every carrier position against every
target state (:func:`pair_costs_kernel`, :func:`pair_cost_group_sums_kernel`: 10^6-10^7 pairs
per planning window, over 10^8 pairs/s) and the cost of given losses
(:func:`stage_costs_kernel`, :func:`hide_factors_kernel`). ``tests/bot_env/test_world.py`` and
``tests/bot_env/acoustics/test_field.py`` check them against the rule written out.

The packed arguments are :meth:`bot_env.world.World.packed_fields`'s: ``cw_values``,
``cs_values`` (K, Z, R) the C^W and C^S fields of the K targets on one grid, ``grid`` (4,) its
(range step, depth step, max range, max depth) in m, ``cw_alpha``, ``cs_alpha`` (K,) the fields'
volume absorption (dB/m, used beyond max range), ``weights`` (K,) the cost weights alpha_k and
``hide`` (4,) the hide factor ``(use_hide 0/1, epsilon, low_db, slope)``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _corner_lerp(values, k, iz, tz, ir, tr):
    """The bilinear step of :func:`bilinear` from its cell indices and fractions."""
    a = values[k, iz, ir]
    b = values[k, iz, ir + 1]
    c = values[k, iz + 1, ir]
    d = values[k, iz + 1, ir + 1]
    top = a + tr * (b - a)
    return top + tz * (c + tr * (d - c) - top)


@njit(cache=True, inline="always")
def bilinear(values, k, r, z, dr, dz, max_range, max_depth, alpha):
    """Loss (dB) of field ``k`` of ``values`` (K, Z, R) at range ``r`` >= 0 and depth ``z`` (m).

    Bilinear in the grid cell (depth clamped to ``[0, max_depth]``); beyond ``max_range``,
    the edge value plus ``10 log10(r / max_range) + alpha_k (r - max_range)``.
    """
    fr = min(r, max_range) / dr
    fz = min(max(z, 0.0), max_depth) / dz
    ir = min(int(fr), values.shape[2] - 2)
    iz = min(int(fz), values.shape[1] - 2)
    out = _corner_lerp(values, k, iz, fz - iz, ir, fr - ir)
    if r > max_range:
        out += 10.0 * math.log10(r / max_range) + alpha[k] * (r - max_range)
    return out


@njit(cache=True, inline="always")
def hide_factor(cs, hide):
    """The hide factor ``f(C^S) = clip(1 + slope (C^S - low_db), epsilon, 1)``.

    ``hide = (use_hide, epsilon, low_db, slope)``: 1 below ``low_db``, ``epsilon`` from
    ``high_db`` on, linear between (paper eq. 9).
    """
    return min(1.0, max(hide[1], 1.0 + hide[3] * (cs - hide[2])))


@njit(cache=True, inline="always")
def cost_term(weight, cw, cs, hide):
    """One target's term of the stage cost: ``alpha C^W``, times :func:`hide_factor` when used."""
    if hide[0] > 0.0:
        return weight * cw * hide_factor(cs, hide)
    return weight * cw


@njit(cache=True)
def tl_lookup(values, r, z, dr, dz, max_range, max_depth, alpha):
    """:func:`bilinear` of one field (Z, R) at m points: ranges ``r`` (m,), depths ``z`` (m,).

    Returns the losses (m,) and False when a range or depth is not finite.
    """
    out = np.empty(r.shape[0])
    stacked = values.reshape(1, values.shape[0], values.shape[1])
    a = np.array([alpha])
    finite = True
    for i in range(r.shape[0]):
        ri, zi = abs(r[i]), z[i]
        if not (math.isfinite(ri) and math.isfinite(zi)):
            finite = False
            ri, zi = 0.0, 0.0
        out[i] = bilinear(stacked, 0, ri, zi, dr, dz, max_range, max_depth, a)
    return out, finite


@njit(cache=True)
def state_losses_kernel(
    carrier, target_xy, cw_values, cs_values, grid, cw_alpha, cs_alpha, weights, hide
):
    """``C^W``, ``C^S`` (n, K) and the stage cost (n,) of n states, and whether all were finite.

    Parameters
    ----------
    carrier : float64 (n, 3)
        Carrier positions (m).
    target_xy : float64 (n, K, 2)
        Target horizontal positions (m).
    cw_values, ..., hide
        The packed fields and cost (see the module docstring).

    Returns
    -------
    cw, cs : float64 (n, K)
        Losses (dB) at the horizontal range and the carrier's depth.
    cost : float64 (n,)
        ``0 + term_1 + term_2 ...`` (:func:`cost_term`), summed in target order.
    finite : bool
        False when a position is not finite (the row's values are then meaningless).
    """
    n, k_n = target_xy.shape[0], target_xy.shape[1]
    dr, dz, max_range, max_depth = grid[0], grid[1], grid[2], grid[3]
    cw = np.empty((n, k_n))
    cs = np.empty((n, k_n))
    cost = np.empty(n)
    finite = True
    for i in range(n):
        cx, cy, z = carrier[i, 0], carrier[i, 1], carrier[i, 2]
        total = 0.0
        for k in range(k_n):
            r = math.hypot(target_xy[i, k, 0] - cx, target_xy[i, k, 1] - cy)
            if not (math.isfinite(r) and math.isfinite(z)):
                finite = False
                r, z = 0.0, 0.0
            w = bilinear(cw_values, k, r, z, dr, dz, max_range, max_depth, cw_alpha)
            s = bilinear(cs_values, k, r, z, dr, dz, max_range, max_depth, cs_alpha)
            cw[i, k] = w
            cs[i, k] = s
            total += cost_term(weights[k], w, s, hide)
        cost[i] = total
    return cw, cs, cost, finite


@njit(cache=True)
def stage_costs_kernel(cw, cs, weights, hide):
    """Stage costs (n,) of given losses ``cw``, ``cs`` (n, K) (:func:`cost_term`, summed)."""
    n, k_n = cw.shape[0], cw.shape[1]
    out = np.empty(n)
    for i in range(n):
        total = 0.0
        for k in range(k_n):
            total += cost_term(weights[k], cw[i, k], cs[i, k], hide)
        out[i] = total
    return out


@njit(cache=True)
def hide_factors_kernel(cs, hide):
    """:func:`hide_factor` of each loss of ``cs`` (m,)."""
    out = np.empty(cs.shape[0])
    for i in range(cs.shape[0]):
        out[i] = hide_factor(cs[i], hide)
    return out


@njit(cache=True)
def _range_terms(cx, cy, target_xy, grid, nr, cw_alpha, cs_alpha, ir, tr, beyond, cw_x, cs_x):
    """Fill, per (target state s, target k), the range part of :func:`bilinear` at (cx, cy).

    The range cell ``ir``, its fraction ``tr``, ``beyond`` the field, and the terms added there
    (``cw_x``, ``cs_x``): :func:`bilinear`'s operations in its order, so the same floats.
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
    """The stage cost against target state ``s`` from its range terms and a depth cell."""
    total = 0.0
    for k in range(ir.shape[1]):
        cw = _corner_lerp(cw_values, k, iz, tz, ir[s, k], tr[s, k])
        if beyond[s, k]:
            cw += cw_x[s, k]
        cs = 0.0
        if hide[0] > 0.0:
            cs = _corner_lerp(cs_values, k, iz, tz, ir[s, k], tr[s, k])
            if beyond[s, k]:
                cs += cs_x[s, k]
        total += cost_term(weights[k], cw, cs, hide)
    return total


@njit(cache=True)
def _pair_cost_rows(positions, target_xy, groups, n_groups, summed, packed):
    """The loop behind both kernels: the cost of every (position, target state) pair.

    Not :func:`bilinear` per pair: the range terms depend only on the horizontal point, so they
    are computed once per run of equal (x, y) (a planning box's fastest axis is depth) and
    reused for every depth: several times faster (``benchmarks/planner.py --part defaults``),
    the same floats (``tests/bot_env/test_world.py``), correct in any order of positions.

    ``summed``: return ``out[p, groups[s]] += cost`` (P, n_groups), else ``out[p, s]`` (P, S).
    """
    cw_values, cs_values, grid, cw_alpha, cs_alpha, weights, hide = packed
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
    cw_values, ..., hide
        The packed fields and cost (see the module docstring).

    Returns
    -------
    float64 (P, S)
    """
    packed = (cw_values, cs_values, grid, cw_alpha, cs_alpha, weights, hide)
    return _pair_cost_rows(positions, target_xy, np.zeros(1, dtype=np.int64), 0, False, packed)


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
    packed = (cw_values, cs_values, grid, cw_alpha, cs_alpha, weights, hide)
    return _pair_cost_rows(positions, target_xy, groups, n_groups, True, packed)
