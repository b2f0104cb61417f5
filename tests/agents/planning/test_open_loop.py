"""The best open-loop plan: exact against enumeration, and its three uses."""

from __future__ import annotations

import itertools

import gymnasium as gym
import numpy as np
import pytest
from helpers import run_actions

import bot_env  # noqa: F401
from agents.base import as_mission
from agents.planning.lattice_mdp import cost_matrix, sample_trajectories
from agents.planning.open_loop import solve_open_loop
from agents.registry import make_agent


def brute_force(mission, position, t0, samples):
    """min over every action sequence of the sample-mean total cost, by enumeration."""
    horizon = samples.shape[1] - 1
    offsets = mission.lattice.offsets
    nominal = mission.nominal_offsets(t0, horizon)
    best, best_seq = np.inf, None
    for seq in itertools.product(range(len(offsets)), repeat=horizon):
        moves = np.cumsum(offsets[list(seq)], axis=0)
        pos = position + nominal[1:] + moves  # (H, 3)
        if not mission.limits.feasible(pos).all():
            continue
        total = sum(
            cost_matrix(mission, pos[k : k + 1], samples[:, k + 1]).mean() for k in range(horizon)
        )
        if total < best - 1e-9:
            best, best_seq = total, list(seq)
    return best, best_seq


@pytest.mark.parametrize(
    ("env_id", "horizon", "start_depth"),
    [("bot_env/Scenario1-v0", 3, 300.0), ("bot_env/Scenario3-v0", 2, 40.0)],
)
def test_the_open_loop_dp_is_the_enumerated_optimum(env_id, horizon, start_depth):
    env = gym.make(env_id)
    _, info = env.reset(seed=3)
    mission = as_mission(env)
    position = info["carrier_position"].copy()
    position[2] = start_depth  # near the surface in 3-D: some moves are infeasible
    rng = np.random.default_rng(0)
    cov = np.broadcast_to(np.diag([4e5, 1.0, 4e5, 1.0]), (mission.n_targets, 4, 4))
    samples = sample_trajectories(mission, info["belief_mean"], cov, horizon, 8, rng)
    sol = solve_open_loop(mission, position, int(info["time_index"]), samples)
    best, best_seq = brute_force(mission, position, int(info["time_index"]), samples)
    assert sol.expected_cost == pytest.approx(best, abs=1e-9)
    assert sol.plan() == best_seq


def test_the_committed_open_loop_agent_follows_its_plan():
    env = gym.make("bot_env/Scenario3-v0", horizon_steps=6)
    agent = make_agent({"name": "open_loop", "n_samples": 16}, env, seed=2)
    actions = run_actions(env, agent, 2)
    assert actions == agent._plan
    assert len(agent.replan_times) == 1  # planned once, never revised


def test_the_terminal_cost_is_the_open_loop_value_at_the_window_end():
    from agents.planning.planner import PlannerConfig, QuantizedMDPPlanner
    from agents.planning.quantizer_config import QuantizerConfig

    env = gym.make("bot_env/Scenario3-v0", horizon_steps=8)
    obs, info = env.reset(seed=4)
    cfg = PlannerConfig(
        mode="improved",
        quantizer=QuantizerConfig(n_points=20, n_runs=2000),
        horizon=3,
        terminal="open_loop",
        terminal_samples=16,
    )
    agent = QuantizedMDPPlanner(env, 4, cfg)
    from bot_env.envs.decision_view import decision_view

    agent.decide(obs, decision_view(info))
    plan = agent.plan
    # J_3 = C_3: the same for every grid point, finite where feasible, and the mean of an
    # open-loop value from the last box (an expected sum over the 5 steps left after it)
    term = plan.solution.values[3]
    feasible = plan.window.feasible[3]
    assert np.ptp(term[feasible], axis=-1).max() == 0.0
    assert np.isfinite(term[feasible]).all()
    per_step = term[feasible][:, 0] / 5
    assert 40.0 < per_step.min() and per_step.max() < 140.0  # dB per step, physical
    assert plan.forecast > 0 and np.isfinite(plan.forecast)


def test_a_window_to_the_mission_end_has_no_terminal_cost():
    from agents.planning.planner import PlannerConfig, QuantizedMDPPlanner
    from agents.planning.quantizer_config import QuantizerConfig

    env = gym.make("bot_env/Scenario3-v0", horizon_steps=3)
    q = QuantizerConfig(n_points=20, n_runs=2000)
    cfg = PlannerConfig(mode="improved", quantizer=q, horizon=5, terminal="open_loop")
    off = PlannerConfig(mode="improved", quantizer=q, horizon=5)
    a = run_actions(env, QuantizedMDPPlanner(env, 1, cfg), 1)
    b = run_actions(env, QuantizedMDPPlanner(env, 1, off), 1)
    assert a == b  # the window covers the mission: the terminal option changes nothing


def test_per_sample_values_are_each_futures_deterministic_dp():
    env = gym.make("bot_env/Scenario3-v0")
    _, info = env.reset(seed=5)
    mission = as_mission(env)
    rng = np.random.default_rng(1)
    futures = sample_trajectories(mission, info["belief_mean"], info["belief_cov"], 3, 4, rng)
    from agents.planning.open_loop import solve_per_sample

    per = solve_per_sample(mission, info["carrier_position"], int(info["time_index"]), futures)
    for s in range(4):
        one = solve_open_loop(
            mission, info["carrier_position"], int(info["time_index"]), futures[s : s + 1]
        )
        for k in range(4):
            np.testing.assert_allclose(per.solution.values[k][..., s], one.values(k))


def test_the_qmdp_terminal_is_finite_and_no_larger_than_the_open_loop_one():
    """Knowing the future can only help: the clairvoyant value averaged over the futures is
    at most the open-loop value on the same futures (QMDP is optimistic)."""
    from agents.planning.open_loop import solve_per_sample

    env = gym.make("bot_env/Scenario3-v0")
    _, info = env.reset(seed=6)
    mission = as_mission(env)
    rng = np.random.default_rng(2)
    futures = sample_trajectories(mission, info["belief_mean"], info["belief_cov"], 4, 8, rng)
    pos, t0 = info["carrier_position"], int(info["time_index"])
    qmdp = solve_per_sample(mission, pos, t0, futures).solution.values[2].mean(axis=-1)
    ol = solve_open_loop(mission, pos, t0, futures).values(2)
    feasible = np.isfinite(ol)
    assert (qmdp[feasible] <= ol[feasible] + 1e-9).all()
