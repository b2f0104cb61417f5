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
def _range_terms(cx, cy, target_xy, grid, nr, cw_alpha, cs_alpha, ir, tr, cw_x, cs_x):
    """Fill, per (target k, target state s), the range part of :func:`bilinear` at (cx, cy).

    The range cell ``ir``, its fraction ``tr`` and the terms added beyond the field (``cw_x``,
    ``cs_x``; 0.0 inside it, and ``x + 0.0`` is ``x``): :func:`bilinear`'s operations in its
    order, so the same floats. Arrays (K, S), contiguous along the states.
    """
    dr, max_range = grid[0], grid[2]
    for k in range(target_xy.shape[1]):
        for s in range(target_xy.shape[0]):
            r = math.hypot(target_xy[s, k, 0] - cx, target_xy[s, k, 1] - cy)
            fr = min(r, max_range) / dr
            i = min(int(fr), nr - 2)
            ir[k, s] = i
            tr[k, s] = fr - i
            if r > max_range:
                spread = 10.0 * math.log10(r / max_range)
                cw_x[k, s] = spread + cw_alpha[k] * (r - max_range)
                cs_x[k, s] = spread + cs_alpha[k] * (r - max_range)
            else:
                cw_x[k, s] = 0.0
                cs_x[k, s] = 0.0


@njit(cache=True, inline="always")
def _row_lerp(top_row, bottom_row, tz, on_row, i, t):
    """:func:`_corner_lerp` from the field's two depth rows (the same operations and float).

    ``on_row`` (``tz == 0``: a depth on a field row, as every lattice depth that is a multiple
    of the field's depth step): ``top + 0.0 * (...)`` is ``top`` because a field's values are
    finite (:class:`~bot_env.acoustics.field.TLField` refuses others), so the second row is
    not read, the same float for half the loads.
    """
    a = top_row[i]
    top = a + t * (top_row[i + 1] - a)
    if on_row:
        return top
    c = bottom_row[i]
    return top + tz * (c + t * (bottom_row[i + 1] - c) - top)


@njit(cache=True)
def _add_cost_row(row, first, k, iz, tz, ir, tr, cw_x, cs_x, cw_values, cs_values, weights, hide):
    """``row[s] (+)= cost_term`` of target ``k`` against every state s at one depth cell.

    ``first``: store the term (``0.0 + term`` is ``term``), else add it: the target-order sum
    of :func:`state_losses_kernel`. One tight loop over the states per target, the field's two
    depth rows hoisted out of it: about 2x the pairs per second of a loop over states that
    walks the targets inside.
    """
    cw_top, cw_bottom = cw_values[k, iz], cw_values[k, iz + 1]
    weight = weights[k]
    on_row = tz == 0.0
    if hide[0] > 0.0:
        cs_top, cs_bottom = cs_values[k, iz], cs_values[k, iz + 1]
        for s in range(row.shape[0]):
            cw = _row_lerp(cw_top, cw_bottom, tz, on_row, ir[k, s], tr[k, s]) + cw_x[k, s]
            cs = _row_lerp(cs_top, cs_bottom, tz, on_row, ir[k, s], tr[k, s]) + cs_x[k, s]
            term = cost_term(weight, cw, cs, hide)
            row[s] = term if first else row[s] + term
    else:
        for s in range(row.shape[0]):
            cw = _row_lerp(cw_top, cw_bottom, tz, on_row, ir[k, s], tr[k, s]) + cw_x[k, s]
            term = weight * cw
            row[s] = term if first else row[s] + term


@njit(cache=True, inline="always")
def _block_sum(a, lo, n):
    """The numpy sum of at most 128 contiguous terms ``a[lo:lo + n]`` (see :func:`pairwise_sum`)."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[lo + i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    end = n - n % 8
    while i < end:
        j = lo + i
        r0 += a[j]
        r1 += a[j + 1]
        r2 += a[j + 2]
        r3 += a[j + 3]
        r4 += a[j + 4]
        r5 += a[j + 5]
        r6 += a[j + 6]
        r7 += a[j + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@njit(cache=True)
def pairwise_sum(a, n, frames, partials):
    """``a[:n].sum()`` as numpy sums a contiguous float64 row: the same float.

    numpy's pairwise summation (``pairwise_sum`` in its ``loops_utils.h``): fewer than 8 terms
    in order; up to 128 in eight interleaved partial sums combined as ``((r0 + r1) + (r2 +
    r3)) + ((r4 + r5) + (r6 + r7))``, then the remainder; above 128, the two halves (the first
    a multiple of 8) summed apart and added. Written out so that a kernel can average a row
    without storing the matrix and still give ``np.mean``'s float
    (``tests/bot_env/acoustics/test_kernels.py``). The halving is walked with an explicit
    stack (numba cannot cache a recursive function): ``frames`` int64 (64, 2) and
    ``partials`` float64 (64,) are scratch space, enough for any n below 2^30.
    """
    if n <= 128:
        return _block_sum(a, 0, n)
    top, count = 1, 0  # frames in use; partial sums in use
    frames[0, 0], frames[0, 1] = 0, n
    while top > 0:
        top -= 1
        lo, m = frames[top, 0], frames[top, 1]
        if m < 0:  # both halves done: their sum (a + b == b + a, so the order is immaterial)
            count -= 1
            partials[count - 1] = partials[count - 1] + partials[count]
        elif m <= 128:
            partials[count] = _block_sum(a, lo, m)
            count += 1
        else:
            half = m // 2
            half -= half % 8
            frames[top, 0], frames[top, 1] = 0, -1
            frames[top + 1, 0], frames[top + 1, 1] = lo + half, m - half
            frames[top + 2, 0], frames[top + 2, 1] = lo, half
            top += 3
    return partials[0]


_MATRIX, _GROUP_SUMS, _MEANS = 0, 1, 2  # what _pair_cost_rows returns


@njit(cache=True)
def _pair_cost_rows(positions, target_xy, groups, n_groups, mode, packed):
    """The loop behind the three kernels: the cost of every (position, target state) pair.

    Not :func:`bilinear` per pair: the range terms depend only on the horizontal point, so they
    are computed once per run of equal (x, y) (a planning box's fastest axis is depth) and
    reused for every depth: several times faster (``benchmarks/planner.py --part defaults``),
    the same floats (``tests/bot_env/test_world.py``), correct in any order of positions.

    ``mode``: ``_MATRIX`` returns ``out[p, s]`` (P, S); ``_GROUP_SUMS`` ``out[p, groups[s]] +=
    cost`` in the order of s (P, n_groups); ``_MEANS`` each row's mean (P, 1) by
    :func:`pairwise_sum`, without the (P, S) matrix (hundreds of MB for a whole-mission box of
    256 futures).
    """
    cw_values, cs_values, grid, cw_alpha, cs_alpha, weights, hide = packed
    n_p = positions.shape[0]
    n_s, n_k = target_xy.shape[0], target_xy.shape[1]
    nz, nr = cw_values.shape[1], cw_values.shape[2]
    dz, max_depth = grid[1], grid[3]
    if mode == _GROUP_SUMS:
        out = np.zeros((n_p, n_groups))
    elif mode == _MEANS:
        out = np.empty((n_p, 1))
    else:
        out = np.empty((n_p, n_s))
    row = np.empty(n_s)
    frames = np.empty((64, 2), dtype=np.int64)
    partials = np.empty(64)
    ir = np.empty((n_k, n_s), dtype=np.int64)
    tr = np.empty((n_k, n_s))
    cw_x = np.zeros((n_k, n_s))
    cs_x = np.zeros((n_k, n_s))
    px, py = np.nan, np.nan
    for p in range(n_p):
        cx, cy, cz = positions[p, 0], positions[p, 1], positions[p, 2]
        if not (cx == px and cy == py):  # a new horizontal point: its ranges to every state
            _range_terms(cx, cy, target_xy, grid, nr, cw_alpha, cs_alpha, ir, tr, cw_x, cs_x)
            px, py = cx, cy
        fz = min(max(cz, 0.0), max_depth) / dz
        iz = min(int(fz), nz - 2)
        tz = fz - iz
        if n_k == 0:
            row[:] = 0.0
        for k in range(n_k):
            _add_cost_row(
                row, k == 0, k, iz, tz, ir, tr, cw_x, cs_x, cw_values, cs_values, weights, hide
            )
        if mode == _GROUP_SUMS:
            for s in range(n_s):
                out[p, groups[s]] += row[s]
        elif mode == _MEANS:
            out[p, 0] = pairwise_sum(row, n_s, frames, partials) / n_s
        else:
            out[p, :] = row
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
    return _pair_cost_rows(positions, target_xy, np.zeros(1, dtype=np.int64), 0, _MATRIX, packed)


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
    return _pair_cost_rows(positions, target_xy, groups, n_groups, _GROUP_SUMS, packed)


@njit(cache=True)
def pair_cost_means_kernel(
    positions, target_xy, cw_values, cs_values, grid, cw_alpha, cs_alpha, weights, hide
):
    """Per position, the mean stage cost over the target states.

    ``np.mean(matrix, axis=1, keepdims=True)`` of :func:`pair_costs_kernel`'s matrix to the
    last bit, without building it.

    Parameters
    ----------
    positions : float64 (P, 3)
    target_xy : float64 (S, K, 2)
    cw_values, ..., hide
        The packed fields and cost (see the module docstring).

    Returns
    -------
    float64 (P, 1)
    """
    packed = (cw_values, cs_values, grid, cw_alpha, cs_alpha, weights, hide)
    return _pair_cost_rows(positions, target_xy, np.zeros(1, dtype=np.int64), 0, _MEANS, packed)
