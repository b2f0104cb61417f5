"""Backward dynamic programming on the carrier lattice x target quantization grids.

This is Algorithm 2 of Zhang, de Saporta, Dufour et al., "Quantization and stochastic control of
trajectories of underwater vehicle in bearings-only tracking". A state at time ``t`` is a pair
``(l, i)``: ``l`` a point of the carrier's control lattice, ``i`` a point of the target's
quantization grid at ``t`` (``M_t`` points). The carrier moves deterministically,
``l_{t+1} = l_t + a`` (in lattice *index* space a move is a shift by ``(i1, i2, i3)``; the nominal
course displacement lives in the positions the caller computes), and the target's chain moves
with the quantized transition matrices ``P^t`` of shape ``(M_t, M_{t+1})``::

    J_N(l, i) = C_N(l, i)
    J_t(l, i) = opt_{a feasible} sum_j P^t_ij [c_{t+1}(l + a, j) + J_{t+1}(l + a, j)]
    a*_t(l, i) = argopt of the same

The points the carrier can reach at time ``t`` are the *index box* ``|n_j| <= t L_j`` (shape
``B_t``, :func:`box_shape`), ``n`` relative to the start, so ``n + a`` for ``n`` in box ``t``
is always inside box ``t + 1``. Arrays over a box are indexed by ``n + t L`` (C order).

Conventions
-----------
- Action index ``k`` is the :class:`bot_env.models.carrier.ActionLattice` order: ``(i1, i2, i3)``
  in C order over the lattice ranges (see :func:`action_shifts`); the zero move is
  ``n_actions // 2``.
- Ties are broken toward the *smallest* action index, so the policy is deterministic.
- A move is feasible when the next lattice point is allowed (``feasible[t]``); if no move from
  ``(n, i)`` is feasible, ``J_t(n, i)`` is ``+inf`` (min) or ``-inf`` (max) and the policy -1.
  Such dead ends propagate backward only through transitions of positive probability: a term
  with ``P_ij = 0`` contributes nothing, even when its value is infinite.
- Stage and terminal costs must be finite at feasible points; their values at infeasible points
  are ignored (they may be NaN).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

__all__ = ["DPSolution", "action_shifts", "box_offsets", "box_shape", "solve_lattice_dp"]

_OPTS = ("min", "max")


# ---------------------------------------------------------------------------- lattice boxes


def _check_half_width(half_width: Sequence[int]) -> tuple[int, int, int]:
    try:
        hw = tuple(int(h) for h in half_width)
    except (TypeError, ValueError):
        raise ValueError(
            f"half_width must be three non-negative integers, got {half_width!r}"
        ) from None
    if len(hw) != 3 or any(h < 0 for h in hw) or any(int(h) != h for h in half_width):
        raise ValueError(f"half_width must be three non-negative integers, got {half_width!r}")
    return (hw[0], hw[1], hw[2])


def box_shape(t: int, half_width: Sequence[int]) -> tuple[int, int, int]:
    """Shape ``B_t = (2 t L1 + 1, 2 t L2 + 1, 2 t L3 + 1)`` of the lattice box at time ``t >= 0``.

    ``half_width`` is the control ranges ``(L1, L2, L3)``.
    """
    if t < 0:
        raise ValueError(f"t must be >= 0, got {t}")
    hw = _check_half_width(half_width)
    return tuple(2 * t * h + 1 for h in hw)  # type: ignore[return-value]


def box_offsets(t: int, half_width: Sequence[int]) -> np.ndarray:
    """Lattice index ``n`` (relative to the start) of every point of box ``t``: (prod(B_t), 3).

    Row ``r`` is the point stored at flat index ``r`` of an array of shape ``B_t`` (C order),
    so ``box_offsets(t, hw) * step`` (plus the carrier's nominal position at ``t``) gives the
    positions at which to evaluate costs and feasibility. Arguments as :func:`box_shape`.
    """
    shape = box_shape(t, half_width)
    hw = np.asarray(_check_half_width(half_width))
    return np.indices(shape).reshape(3, -1).T - t * hw


def action_shifts(half_width: Sequence[int]) -> np.ndarray:
    """Lattice index shift (n_actions, 3) of every action: ``ActionLattice.offsets / step``."""
    return box_offsets(1, half_width)


# ---------------------------------------------------------------------------- solution


def _worst(opt: str) -> float:
    """Value of a state with no feasible action: ``+inf`` for min, ``-inf`` for max."""
    return np.inf if opt == "min" else -np.inf


def _expect(values: np.ndarray, p_transposed: np.ndarray, worst: float) -> np.ndarray:
    """``values @ p_transposed``; a non-finite value (dead end) with positive mass: ``worst``."""
    bad = ~np.isfinite(values)
    if not bad.any():
        return values @ p_transposed
    out = np.where(bad, 0.0, values) @ p_transposed
    hit = (bad.astype(float) @ (p_transposed > 0).astype(float)) > 0
    out[hit] = worst
    return out


@dataclass
class DPSolution:
    """Value functions and optimal policy of :func:`solve_lattice_dp`.

    Attributes
    ----------
    values : list of np.ndarray
        ``J_t`` for ``t = 0..N``, shape ``B_t + (M_t,)``.
    policy : list of np.ndarray of int32
        ``a*_t`` for ``t = 0..N-1``, action indices in ``ActionLattice`` order, shape
        ``B_t + (M_t,)``; -1 where no action is feasible.
    opt : str
        ``"min"`` or ``"max"``.
    half_width : tuple of 3 int
    stage_costs, transitions, feasible :
        The problem's inputs (kept by reference, for :meth:`q_values`).
    """

    values: list[np.ndarray]
    policy: list[np.ndarray]
    opt: str
    half_width: tuple[int, int, int] = (0, 0, 0)
    stage_costs: list[np.ndarray] = field(default_factory=list, repr=False)
    transitions: list[np.ndarray] = field(default_factory=list, repr=False)
    feasible: list[np.ndarray] = field(default_factory=list, repr=False)

    @property
    def horizon(self) -> int:
        """Number of decision steps ``N``."""
        return len(self.policy)

    def _index(
        self, t: int, lattice_index: Sequence[int], grid_index: int, arrays: list[np.ndarray]
    ) -> tuple[int, int, int, int]:
        """Array index of state ``(n, i)`` at time ``t`` in ``arrays[t]``."""
        if not 0 <= t < len(arrays):
            raise IndexError(f"t must be in [0, {len(arrays) - 1}], got {t}")
        n = tuple(int(v) for v in lattice_index)
        if len(n) != 3:
            raise ValueError(f"lattice_index must have 3 components, got {lattice_index!r}")
        box = tuple(v + t * h for v, h in zip(n, self.half_width, strict=True))
        m_t = arrays[t].shape[-1]
        shape = arrays[t].shape[:3]
        if any(not 0 <= b < s for b, s in zip(box, shape, strict=True)):
            bound = tuple(t * h for h in self.half_width)
            raise IndexError(f"lattice_index {n} is outside box {t} (|n_j| <= {bound})")
        if not 0 <= grid_index < m_t:
            raise IndexError(f"grid_index must be in [0, {m_t - 1}] at t = {t}, got {grid_index}")
        return (*box, int(grid_index))  # type: ignore[return-value]

    def action(self, t: int, lattice_index: Sequence[int], grid_index: int) -> int:
        """Optimal action index at time ``t`` (``0 <= t < N``), or -1 if none is feasible.

        Parameters
        ----------
        t : int
            Decision time.
        lattice_index : tuple of 3 int
            Carrier lattice point ``n`` relative to the start (may be negative).
        grid_index : int
            Target quantization grid point ``i`` at ``t``.
        """
        index = self._index(t, lattice_index, grid_index, self.policy)
        return int(self.policy[t][index])

    def value(self, t: int, lattice_index: Sequence[int], grid_index: int) -> float:
        """Optimal cost-to-go ``J_t(n, i)`` (``0 <= t <= N``); same arguments as :meth:`action`."""
        index = self._index(t, lattice_index, grid_index, self.values)
        return float(self.values[t][index])

    def q_values(self, t: int, lattice_index: Sequence[int], grid_index: int) -> np.ndarray:
        """``Q_t(n, i, a) = sum_j P^t_ij [c_{t+1}(n + a, j) + J_{t+1}(n + a, j)]``, (n_actions,).

        Same arguments as :meth:`action`. Infeasible actions get ``+inf`` (min) / ``-inf`` (max).
        """
        *box, i = self._index(t, lattice_index, grid_index, self.policy)
        shifts = action_shifts(self.half_width)
        nxt = tuple((np.asarray(box) + shifts + np.asarray(self.half_width)).T)
        worst = _worst(self.opt)
        g = self.stage_costs[t][nxt] + self.values[t + 1][nxt]  # (n_actions, M_{t+1})
        ok = self.feasible[t][nxt]
        g[~ok] = 0.0
        q = _expect(g, self.transitions[t][i][:, None], worst)[:, 0]
        q[~ok] = worst
        return q


# ---------------------------------------------------------------------------- validation


def _validate(
    stage_costs: Sequence[np.ndarray],
    transitions: Sequence[np.ndarray],
    hw: tuple[int, int, int],
    feasible: Sequence[np.ndarray] | None,
    terminal_cost: np.ndarray | None,
) -> tuple[list[np.ndarray], list[np.ndarray], list[np.ndarray], np.ndarray]:
    """Check shapes and values; return float/bool arrays (costs, transitions, masks, terminal)."""
    _check_lengths(stage_costs, transitions, feasible)
    trans = _checked_transitions(transitions)
    costs, masks = [], []
    for t in range(len(stage_costs)):
        c, m = _checked_stage(t, stage_costs[t], trans[t], hw, feasible)
        costs.append(c)
        masks.append(m)
    return costs, trans, masks, _checked_terminal(terminal_cost, costs[-1].shape, masks[-1])


def _check_lengths(
    stage_costs: Sequence[np.ndarray],
    transitions: Sequence[np.ndarray],
    feasible: Sequence[np.ndarray] | None,
) -> None:
    """Raise unless there are ``N >= 1`` stage costs and as many transitions (and masks)."""
    n_steps = len(stage_costs)
    if n_steps == 0:
        raise ValueError("stage_costs must hold N >= 1 arrays, got none")
    if len(transitions) != n_steps:
        raise ValueError(
            f"transitions must hold N = len(stage_costs) = {n_steps} arrays, got {len(transitions)}"
        )
    if feasible is not None and len(feasible) != n_steps:
        raise ValueError(
            f"feasible must hold N = len(stage_costs) = {n_steps} arrays, got {len(feasible)}"
        )


def _checked_transitions(transitions: Sequence[np.ndarray]) -> list[np.ndarray]:
    """The transition matrices as float arrays: 2-D, chained shapes, non-negative, finite."""
    trans = [np.asarray(p, dtype=float) for p in transitions]
    for t, p in enumerate(trans):
        if p.ndim != 2:
            raise ValueError(f"transitions[{t}] must be 2-D (M_{t}, M_{t + 1}), got {p.shape}")
        if t > 0 and p.shape[0] != trans[t - 1].shape[1]:
            expected = (trans[t - 1].shape[1], "M_{t+1}")
            raise ValueError(
                f"transitions[{t}] must have shape {expected} (rows = columns of "
                f"transitions[{t - 1}]), got {p.shape}"
            )
        if not np.all(np.isfinite(p)) or np.any(p < 0):
            raise ValueError(f"transitions[{t}] must hold finite non-negative probabilities")
    return trans


def _checked_stage(
    t: int,
    stage_cost: np.ndarray,
    transition: np.ndarray,
    hw: tuple[int, int, int],
    feasible: Sequence[np.ndarray] | None,
) -> tuple[np.ndarray, np.ndarray]:
    """Stage cost ``t`` as floats (``B_{t+1} + (M_{t+1},)``) and its mask of feasible points."""
    shape = (*box_shape(t + 1, hw), transition.shape[1])
    c = np.asarray(stage_cost, dtype=float)
    if c.shape != shape:
        raise ValueError(
            f"stage_costs[{t}] must have shape B_{t + 1} + (M_{t + 1},) = {shape}, got {c.shape}"
        )
    if feasible is None:
        m = np.ones(shape[:3], dtype=bool)
    else:
        m = np.asarray(feasible[t])
        if m.shape != shape[:3]:
            raise ValueError(
                f"feasible[{t}] must have shape B_{t + 1} = {shape[:3]}, got {m.shape}"
            )
        if m.dtype != bool:
            raise ValueError(f"feasible[{t}] must be a boolean array, got dtype {m.dtype}")
    if not np.all(np.isfinite(c[m])):
        raise ValueError(f"stage_costs[{t}] must be finite at the feasible lattice points")
    return c, m


def _checked_terminal(
    terminal_cost: np.ndarray | None, shape_n: tuple[int, ...], mask_n: np.ndarray
) -> np.ndarray:
    """The terminal cost as a float array of shape ``B_N + (M_N,)`` (zeros by default)."""
    if terminal_cost is None:
        return np.zeros(shape_n)
    term = np.asarray(terminal_cost, dtype=float)
    if term.shape != shape_n:
        raise ValueError(
            f"terminal_cost must have shape B_N + (M_N,) = {shape_n}, got {term.shape}"
        )
    if not np.all(np.isfinite(term[mask_n])):
        raise ValueError("terminal_cost must be finite at the feasible lattice points of N")
    return term


# ---------------------------------------------------------------------------- solver


def _backup(
    e_next: np.ndarray, hw: tuple[int, int, int], t: int, opt: str
) -> tuple[np.ndarray, np.ndarray]:
    """``J_t(n, i) = opt_a E[n + a, i]`` and its smallest optimal action (-1: none feasible).

    ``e_next`` (``B_{t+1} + (M_t,)``) is already ``worst`` at infeasible points.
    """
    b = box_shape(t, hw)
    best = np.full((*b, e_next.shape[-1]), _worst(opt))
    policy = np.full(best.shape, -1, dtype=np.int32)
    for k, (s1, s2, s3) in enumerate(action_shifts(hw) + np.asarray(hw)):
        q = e_next[s1 : s1 + b[0], s2 : s2 + b[1], s3 : s3 + b[2]]
        better = q < best if opt == "min" else q > best  # strict: ties keep the smaller index
        np.copyto(best, q, where=better)
        policy[better] = k
    return best, policy


def solve_lattice_dp(
    stage_costs: Sequence[np.ndarray],
    transitions: Sequence[np.ndarray],
    half_width: tuple[int, int, int],
    feasible: Sequence[np.ndarray] | None = None,
    opt: str = "min",
    terminal_cost: np.ndarray | None = None,
) -> DPSolution:
    """Solve the lattice x quantization-grid MDP by backward induction (paper's Algorithm 2).

    Each step is vectorized over all states: ``E = (c_{t+1} + J_{t+1}) @ P^t.T`` (one matrix
    product over the target's next grid point), then an opt over ``n_actions`` shifted slices
    of the box. Ties go to the smallest action index.

    Parameters
    ----------
    stage_costs : sequence of N np.ndarray
        ``stage_costs[t]`` has shape ``B_{t+1} + (M_{t+1},)``: ``c_{t+1}(m, j)`` at the points
        ``m`` of box ``t + 1`` (see :func:`box_offsets`). Must be finite where feasible.
    transitions : sequence of N np.ndarray
        ``transitions[t]`` has shape ``(M_t, M_{t+1})``: the quantized chain's ``P^t``
        (non-negative; rows are expected, not required, to sum to 1).
    half_width : tuple of 3 int
        Control ranges ``(L1, L2, L3)`` of the action lattice.
    feasible : sequence of N bool np.ndarray, optional
        ``feasible[t]`` has shape ``B_{t+1}``: whether lattice point ``m`` is allowed at
        ``t + 1``. Default: everything allowed.
    opt : {"min", "max"}
        Minimize or maximize the expected total cost.
    terminal_cost : np.ndarray, optional
        ``C_N``, shape ``B_N + (M_N,)``; default zeros.

    Raises
    ------
    ValueError
        On a bad ``opt``, ``half_width``, a shape mismatch (the message names the argument and
        the expected shape), negative probabilities, or non-finite costs at feasible points.
    """
    if opt not in _OPTS:
        raise ValueError(f"opt must be 'min' or 'max', got {opt!r}")
    hw = _check_half_width(half_width)
    costs, trans, masks, term = _validate(stage_costs, transitions, hw, feasible, terminal_cost)
    values, policy = _backward_induction(costs, trans, masks, term, hw, opt)
    return DPSolution(
        values=values,
        policy=policy,
        opt=opt,
        half_width=hw,
        stage_costs=costs,
        transitions=trans,
        feasible=masks,
    )


def _backward_induction(
    costs: list[np.ndarray],
    trans: list[np.ndarray],
    masks: list[np.ndarray],
    term: np.ndarray,
    hw: tuple[int, int, int],
    opt: str,
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Values ``J_0 .. J_N`` and policies ``a*_0 .. a*_{N-1}`` of validated inputs, backward."""
    worst = _worst(opt)
    n_steps = len(costs)
    values: list[np.ndarray] = [term] * (n_steps + 1)
    policy: list[np.ndarray] = [np.empty(0, dtype=np.int32)] * n_steps
    for t in range(n_steps - 1, -1, -1):
        g = costs[t] + values[t + 1]  # B_{t+1} x M_{t+1}
        g[~masks[t]] = 0.0  # ignored below; keeps NaN/inf at infeasible points out of the sum
        e_next = _expect(g, trans[t].T, worst)  # B_{t+1} x M_t
        e_next[~masks[t]] = worst
        values[t], policy[t] = _backup(e_next, hw, t, opt)
    return values, policy
