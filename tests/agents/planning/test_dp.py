"""Tests of the lattice DP (agents/planning/dp.py) against independent brute force."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from agents.planning.dp import (
    DPSolution,
    action_shifts,
    box_offsets,
    box_shape,
    solve_lattice_dp,
)
from bot_env.models.carrier import ActionLattice

# ---------------------------------------------------------------------------- problem factory


def random_problem(
    rng: np.random.Generator,
    n_steps: int,
    grid_sizes: list[int],
    half_width: tuple[int, int, int],
    p_feasible: float = 0.75,
    p_zero: float = 0.3,
) -> dict:
    """Random costs, sparse-ish stochastic matrices, random masks (NaN costs where infeasible)."""
    costs, trans, masks = [], [], []
    for t in range(n_steps):
        b = box_shape(t + 1, half_width)
        p = rng.random((grid_sizes[t], grid_sizes[t + 1]))
        p[rng.random(p.shape) < p_zero] = 0.0
        p[np.arange(p.shape[0]), rng.integers(p.shape[1], size=p.shape[0])] += 0.1  # no 0 row
        trans.append(p / p.sum(axis=1, keepdims=True))
        mask = rng.random(b) < p_feasible
        c = rng.normal(size=(*b, grid_sizes[t + 1]))
        c[~mask] = np.nan  # must be ignored
        costs.append(c)
        masks.append(mask)
    terminal = rng.normal(size=(*box_shape(n_steps, half_width), grid_sizes[n_steps]))
    return {
        "stage_costs": costs,
        "transitions": trans,
        "feasible": masks,
        "half_width": half_width,
        "terminal_cost": terminal,
    }


# ---------------------------------------------------------------------------- brute force


def _box(t: int, n: tuple[int, ...], hw: tuple[int, int, int]) -> tuple[int, ...]:
    return tuple(v + t * h for v, h in zip(n, hw, strict=True))


def _moves(hw: tuple[int, int, int]) -> list[tuple[int, int, int]]:
    """All shifts, enumerated independently of agents.planning.dp, in C order."""
    return list(itertools.product(*(range(-h, h + 1) for h in hw)))


def _expectation(prob: dict, t: int, m: tuple[int, ...], i: int, tail) -> float:
    """sum over j with P_ij > 0 of P_ij [c_{t+1}(m, j) + tail(t + 1, m, j)]."""
    hw = prob["half_width"]
    p = prob["transitions"][t][i]
    c = prob["stage_costs"][t][_box(t + 1, m, hw)]
    return sum(p[j] * (c[j] + tail(t + 1, m, j)) for j in range(len(p)) if p[j] > 0)


def brute_value(prob: dict, opt: str, t: int, n: tuple[int, ...], i: int) -> float:
    """Expectimax over every action at every node (closed-loop in the target's state)."""
    n_steps = len(prob["stage_costs"])
    hw = prob["half_width"]
    if t == n_steps:
        return float(prob["terminal_cost"][(*_box(t, n, hw), i)])
    best = np.inf if opt == "min" else -np.inf
    pick = min if opt == "min" else max
    for a in _moves(hw):
        m = tuple(v + d for v, d in zip(n, a, strict=True))
        if not prob["feasible"][t][_box(t + 1, m, hw)]:
            continue
        q = _expectation(prob, t, m, i, lambda s, mm, j: brute_value(prob, opt, s, mm, j))
        best = pick(best, q)
    return best


def policy_value(prob: dict, sol: DPSolution, t: int, n: tuple[int, ...], i: int) -> float:
    """Exact expected cost of following ``sol``'s policy from ``(t, n, i)``."""
    n_steps = len(prob["stage_costs"])
    hw = prob["half_width"]
    if t == n_steps:
        return float(prob["terminal_cost"][(*_box(t, n, hw), i)])
    k = sol.action(t, n, i)
    if k < 0:
        return np.inf if sol.opt == "min" else -np.inf
    a = _moves(hw)[k]
    m = tuple(v + d for v, d in zip(n, a, strict=True))
    assert prob["feasible"][t][_box(t + 1, m, hw)], "policy chose an infeasible move"
    return _expectation(prob, t, m, i, lambda s, mm, j: policy_value(prob, sol, s, mm, j))


# ---------------------------------------------------------------------------- vs brute force

CASES = [  # (seed, N, half_width, probability that a lattice point is feasible)
    (0, 2, (0, 0, 1), 0.75),
    (1, 3, (0, 0, 1), 0.5),
    (2, 2, (1, 0, 1), 0.75),
    (3, 3, (1, 0, 1), 0.4),
    (4, 3, (0, 1, 1), 0.5),
    (5, 2, (1, 1, 0), 0.75),
    (6, 3, (0, 0, 1), 0.6),
]


def _case(seed: int, n_steps: int, hw: tuple[int, int, int], p_feasible: float):
    rng = np.random.default_rng(seed)
    sizes = [int(m) for m in rng.integers(2, 4, size=n_steps + 1)]
    return sizes, random_problem(rng, n_steps, sizes, hw, p_feasible=p_feasible)


@pytest.mark.parametrize("opt", ["min", "max"])
@pytest.mark.parametrize(("seed", "n_steps", "hw", "p_feasible"), CASES)
def test_matches_expectimax_brute_force(seed, n_steps, hw, p_feasible, opt):
    sizes, prob = _case(seed, n_steps, hw, p_feasible)
    sol = solve_lattice_dp(opt=opt, **prob)
    start = (0, 0, 0)
    for i in range(sizes[0]):
        expected = brute_value(prob, opt, 0, start, i)
        assert sol.value(0, start, i) == pytest.approx(expected, abs=1e-9, rel=1e-9)
        assert policy_value(prob, sol, 0, start, i) == pytest.approx(expected, abs=1e-9, rel=1e-9)
    # and at every intermediate state (all boxes, all grid points)
    for t in range(1, n_steps):
        for n in map(tuple, box_offsets(t, hw)):
            for i in range(sizes[t]):
                expected = brute_value(prob, opt, t, n, i)
                assert sol.value(t, n, i) == pytest.approx(expected, abs=1e-9, rel=1e-9)
                assert policy_value(prob, sol, t, n, i) == pytest.approx(
                    expected, abs=1e-9, rel=1e-9
                )


def test_brute_force_cases_cover_dead_ends_and_finite_values():
    """The random cases above hold finite optima at the start and dead ends on the way."""
    finite_start = dead = 0
    for case in CASES:
        _, prob = _case(*case)
        sol = solve_lattice_dp(**prob)
        finite_start += int(np.isfinite(sol.values[0]).all())
        dead += sum(int((p == -1).sum()) for p in sol.policy[1:])
        assert any((p == 0).any() for p in prob["transitions"])
    assert finite_start >= len(CASES) - 1
    assert dead > 0


@pytest.mark.parametrize(("opt", "worst"), [("min", np.inf), ("max", -np.inf)])
def test_dead_end_next_to_zero_probability_is_worst_not_nan(opt, worst):
    """A dead end seen through a row with zeros: the Q value is +-inf, never inf * 0 = NaN."""
    hw = (0, 0, 1)
    f1 = np.ones((1, 1, 3), dtype=bool)
    f2 = np.zeros((1, 1, 5), dtype=bool)
    f2[0, 0, 0] = True  # only n = -2 at t = 2: from t = 1 only n = -1 is not a dead end
    trans = [np.eye(2), np.ones((2, 1))]
    costs = [np.ones((1, 1, 3, 2)), np.ones((1, 1, 5, 1))]
    sol = solve_lattice_dp(costs, trans, hw, feasible=[f1, f2], opt=opt)
    np.testing.assert_array_equal(sol.policy[1][0, 0, :, 0], [0, -1, -1])
    for i in range(2):
        np.testing.assert_array_equal(sol.q_values(0, (0, 0, 0), i), [2.0, worst, worst])
        assert sol.value(0, (0, 0, 0), i) == 2.0
        assert sol.action(0, (0, 0, 0), i) == 0
    assert not any(np.isnan(v).any() for v in sol.values)


# ---------------------------------------------------------------------------- deterministic case


@pytest.mark.parametrize("opt", ["min", "max"])
@pytest.mark.parametrize(("seed", "n_steps", "hw"), [(10, 3, (1, 0, 1)), (11, 4, (0, 1, 1))])
def test_deterministic_problem_matches_open_loop_enumeration(seed, n_steps, hw, opt):
    rng = np.random.default_rng(seed)
    prob = random_problem(rng, n_steps, [1] * (n_steps + 1), hw, p_feasible=0.8)
    sol = solve_lattice_dp(opt=opt, **prob)
    moves = _moves(hw)
    totals = []
    for seq in itertools.product(moves, repeat=n_steps):
        n, total = (0, 0, 0), 0.0
        for t, a in enumerate(seq):
            n = tuple(v + d for v, d in zip(n, a, strict=True))
            if not prob["feasible"][t][_box(t + 1, n, hw)]:
                break
            total += prob["stage_costs"][t][(*_box(t + 1, n, hw), 0)]
        else:
            totals.append(total + prob["terminal_cost"][(*_box(n_steps, n, hw), 0)])
    assert totals, "test problem has no feasible sequence"
    best = min(totals) if opt == "min" else max(totals)
    assert sol.value(0, (0, 0, 0), 0) == pytest.approx(best, abs=1e-9, rel=1e-9)


# ---------------------------------------------------------------------------- API details


def test_action_order_matches_action_lattice():
    for hw in [(0, 0, 1), (1, 0, 1), (1, 1, 2), (2, 1, 0)]:
        lattice = ActionLattice(step=(10.0, 20.0, 5.0), half_width=hw)
        shifts = action_shifts(hw)
        np.testing.assert_array_equal(shifts * np.array([10.0, 20.0, 5.0]), lattice.offsets)
        np.testing.assert_array_equal(shifts[lattice.n_actions // 2], [0, 0, 0])
        assert [tuple(s) for s in shifts] == _moves(hw)


def test_box_shape_and_offsets():
    hw = (1, 0, 2)
    assert box_shape(0, hw) == (1, 1, 1)
    assert box_shape(3, hw) == (7, 1, 13)
    off = box_offsets(3, hw)
    assert off.shape == (7 * 13, 3)
    np.testing.assert_array_equal(off[0], [-3, 0, -6])
    np.testing.assert_array_equal(off[-1], [3, 0, 6])
    # C order: flat index r of a B_t array is the point off[r]
    grid = np.arange(7 * 13).reshape(7, 1, 13)
    r = 40
    assert grid[tuple(off[r] + np.array([3, 0, 6]))] == r
    with pytest.raises(ValueError, match="half_width"):
        box_shape(1, (1, -1, 0))


def test_ties_break_toward_smallest_action_index():
    hw = (1, 0, 1)
    trans = [np.ones((1, 1))] * 2
    costs = [np.zeros((*box_shape(t + 1, hw), 1)) for t in range(2)]
    sol = solve_lattice_dp(costs, trans, hw)
    assert np.all(sol.policy[0] == 0) and np.all(sol.policy[1] == 0)
    # forbid the smallest moves' targets at t = 1: index 0 is (-1, 0, -1)
    mask = np.ones(box_shape(1, hw), dtype=bool)
    mask[0, 0, 0] = False
    sol = solve_lattice_dp(costs, trans, hw, feasible=[mask, np.ones(box_shape(2, hw), bool)])
    assert sol.action(0, (0, 0, 0), 0) == 1


def test_q_values_consistent_with_value_and_policy():
    rng = np.random.default_rng(7)
    hw = (1, 0, 1)
    prob = random_problem(rng, 3, [3, 2, 3, 2], hw)
    for opt, pick in [("min", np.min), ("max", np.max)]:
        sol = solve_lattice_dp(opt=opt, **prob)
        for t in range(3):
            for n in map(tuple, box_offsets(t, hw)):
                for i in range(sol.values[t].shape[-1]):
                    q = sol.q_values(t, n, i)
                    assert q.shape == (9,)
                    v = sol.value(t, n, i)
                    assert pick(q) == pytest.approx(v, abs=1e-12)
                    k = sol.action(t, n, i)
                    if k >= 0:
                        assert q[k] == pytest.approx(v, abs=1e-12)
                    else:
                        assert np.all(np.isinf(q))


def test_state_lookup_rejects_points_outside_the_box():
    hw = (0, 0, 1)
    sol = solve_lattice_dp([np.zeros((1, 1, 3, 2))], [np.full((1, 2), 0.5)], hw)
    assert sol.value(1, (0, 0, -1), 1) == 0.0
    with pytest.raises(IndexError, match="outside box"):
        sol.value(1, (0, 0, 2), 0)
    with pytest.raises(IndexError, match="grid_index"):
        sol.action(0, (0, 0, 0), 1)
    with pytest.raises(IndexError, match="t must be"):
        sol.action(1, (0, 0, 0), 0)


# ---------------------------------------------------------------------------- infeasibility


@pytest.mark.parametrize(("opt", "worst"), [("min", np.inf), ("max", -np.inf)])
def test_infeasible_everywhere(opt, worst):
    hw = (1, 0, 1)
    trans = [np.full((2, 2), 0.5)] * 2
    costs = [np.zeros((*box_shape(t + 1, hw), 2)) for t in range(2)]
    masks = [np.zeros(box_shape(t + 1, hw), dtype=bool) for t in range(2)]
    sol = solve_lattice_dp(costs, trans, hw, feasible=masks, opt=opt)
    for t in range(2):
        assert np.all(sol.values[t] == worst)
        assert np.all(sol.policy[t] == -1)
    assert sol.action(0, (0, 0, 0), 1) == -1
    assert sol.value(0, (0, 0, 0), 1) == worst


# ---------------------------------------------------------------------------- validation


def _ok_problem() -> dict:
    hw = (0, 0, 1)
    return {
        "stage_costs": [np.zeros((1, 1, 3, 2)), np.zeros((1, 1, 5, 3))],
        "transitions": [np.full((2, 2), 0.5), np.full((2, 3), 1 / 3)],
        "half_width": hw,
    }


def test_ok_problem_solves():
    sol = solve_lattice_dp(**_ok_problem())
    assert [v.shape for v in sol.values] == [(1, 1, 1, 2), (1, 1, 3, 2), (1, 1, 5, 3)]
    assert [p.shape for p in sol.policy] == [(1, 1, 1, 2), (1, 1, 3, 2)]
    assert sol.policy[0].dtype.kind == "i"


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"opt": "argmin"}, "opt"),
        ({"stage_costs": [np.zeros((1, 1, 3, 2)), np.zeros((1, 1, 4, 3))]}, r"stage_costs\[1\]"),
        ({"stage_costs": [np.zeros((1, 1, 3, 3)), np.zeros((1, 1, 5, 3))]}, r"stage_costs\[0\]"),
        ({"transitions": [np.full((2, 2), 0.5)]}, "transitions must hold"),
        ({"transitions": [np.full((2, 3), 0.5), np.full((2, 3), 0.5)]}, r"transitions\[1\]"),
        ({"transitions": [np.full((2, 2), -0.5), np.full((2, 3), 0.5)]}, "non-negative"),
        ({"feasible": [np.ones((1, 1, 3), bool), np.ones((1, 1, 3), bool)]}, r"feasible\[1\]"),
        ({"feasible": [np.ones((1, 1, 3)), np.ones((1, 1, 5))]}, "boolean"),
        ({"feasible": [np.ones((1, 1, 3), bool)]}, "feasible must hold"),
        ({"terminal_cost": np.zeros((1, 1, 5, 2))}, r"terminal_cost.*\(1, 1, 5, 3\)"),
        ({"half_width": (0, 0)}, "half_width"),
        ({"stage_costs": []}, "stage_costs"),
        ({"stage_costs": [np.full((1, 1, 3, 2), np.nan), np.zeros((1, 1, 5, 3))]}, "finite"),
    ],
)
def test_validation_errors(change, match):
    prob = _ok_problem()
    prob.update(change)
    with pytest.raises(ValueError, match=match):
        solve_lattice_dp(**prob)


def test_error_message_names_expected_shape():
    prob = _ok_problem()
    prob["stage_costs"] = [np.zeros((1, 1, 2, 2)), np.zeros((1, 1, 5, 3))]
    with pytest.raises(ValueError, match=r"\(1, 1, 3, 2\)"):
        solve_lattice_dp(**prob)


# ---------------------------------------------------------------------------- speed sanity


def test_medium_problem_runs():
    """half_width (1, 1, 2), N = 5, M = 100: just solve it (no timing assertion)."""
    rng = np.random.default_rng(0)
    hw, n_steps, m = (1, 1, 2), 5, 100
    trans = [rng.dirichlet(np.ones(m), size=m) for _ in range(n_steps)]
    costs = [rng.random((*box_shape(t + 1, hw), m)) for t in range(n_steps)]
    sol = solve_lattice_dp(costs, trans, hw)
    assert sol.values[0].shape == (1, 1, 1, m)
    assert np.all(np.isfinite(sol.values[0]))
    assert np.all((sol.policy[0] >= 0) & (sol.policy[0] < 45))


def test_a_dead_end_behind_a_zero_probability_is_ignored():
    """A value that is a dead end for one grid point only, seen through a row that gives it
    no mass: it contributes nothing (no inf * 0 = NaN, no worst value).

    N = 3, half_width (0, 0, 1), unit costs, zero terminal cost. At t = 3 only n = -3 is
    allowed, so at t = 2 only n = -2 goes on. P^1 = [[1], [0]]: its grid point 1 has no
    successor, so J_1(n, 1) = 0 for every n while J_1(n, 0) = inf for n = 0, 1 (no move
    reaches n = -2). P^0 = [[0, 1]] puts all the mass on grid point 1: every move at t = 0
    has the value c_1 + J_1(m, 1) = 1.
    """
    hw = (0, 0, 1)
    feasible = [np.ones((1, 1, 3), bool), np.ones((1, 1, 5), bool), np.zeros((1, 1, 7), bool)]
    feasible[2][0, 0, 0] = True
    trans = [np.array([[0.0, 1.0]]), np.array([[1.0], [0.0]]), np.ones((1, 1))]
    costs = [np.ones((1, 1, 3, 2)), np.ones((1, 1, 5, 1)), np.ones((1, 1, 7, 1))]
    sol = solve_lattice_dp(costs, trans, hw, feasible=feasible)
    assert sol.value(1, (0, 0, 0), 0) == np.inf and sol.value(1, (0, 0, 0), 1) == 0.0
    np.testing.assert_array_equal(sol.q_values(0, (0, 0, 0), 0), [1.0, 1.0, 1.0])
    assert sol.value(0, (0, 0, 0), 0) == 1.0 and sol.action(0, (0, 0, 0), 0) == 0


def test_policy_is_int32_action_indices():
    _, prob = _case(0, 2, (0, 0, 1), 0.75)
    sol = solve_lattice_dp(**prob)
    assert len(sol.policy) == 2 and all(p.dtype == np.int32 for p in sol.policy)


def test_terminal_cost_is_ignored_at_infeasible_points():
    """C_N may be NaN where the lattice point of N is not allowed (as the stage costs)."""
    _, prob = _case(1, 3, (0, 0, 1), 0.5)
    term = prob["terminal_cost"].copy()
    term[~prob["feasible"][-1]] = np.nan
    got = solve_lattice_dp(**{**prob, "terminal_cost": term})
    ref = solve_lattice_dp(**prob)
    for a, b in zip(got.values[:-1], ref.values[:-1], strict=True):
        np.testing.assert_array_equal(a, b)
    bad = term.copy()
    bad[prob["feasible"][-1]] = np.nan
    with pytest.raises(ValueError, match="terminal_cost must be finite"):
        solve_lattice_dp(**{**prob, "terminal_cost": bad})
