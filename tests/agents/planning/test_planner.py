"""The quantized-MDP planner on seeded episodes (statistical facts, no wall-clock limits)."""

import gymnasium as gym
import numpy as np
import pytest
from helpers import episode_cost, run_actions

import bot_env  # noqa: F401
from agents.base import RandomFeasible
from agents.baselines import ClairvoyantOracle
from agents.planning.planner import PlannerConfig, QuantizedMDPPlanner
from agents.planning.quantizer_config import QuantizerConfig
from bot_env.validation import ConfigError

SMALL = QuantizerConfig(n_points=40, n_runs=4000)


def test_planner_beats_random_and_is_bounded_by_the_oracle():
    env = gym.make("bot_env/Scenario1-v0", horizon_steps=20)
    seeds = range(20)
    cfg = PlannerConfig(quantizer=SMALL)
    mdp = np.array([episode_cost(env, QuantizedMDPPlanner(env, s, cfg), s) for s in seeds])
    rnd = np.array([episode_cost(env, RandomFeasible(env, s), s) for s in seeds])
    orc = np.array([episode_cost(env, ClairvoyantOracle(env), s) for s in seeds])
    assert np.all(orc <= mdp + 1e-9)
    diff = rnd - mdp
    assert diff.mean() > 3 * diff.std(ddof=1) / np.sqrt(len(diff))


@pytest.mark.parametrize("mode", ["paper", "improved"])
def test_same_seed_same_decisions(mode):
    env = gym.make("bot_env/Scenario3-v0", horizon_steps=6)
    cfg = PlannerConfig(mode=mode, quantizer=SMALL, horizon=3)
    runs = []
    for _ in range(2):
        agent = QuantizedMDPPlanner(env, seed=4, config=cfg)
        runs.append(run_actions(env, agent, 2))
        # paper: horizon splitting, windows of 3 steps; improved: receding, every step
        assert len(agent.replan_times) == (2 if mode == "paper" else 6)
    assert runs[0] == runs[1]


@pytest.mark.parametrize("mode, replans", [("paper", 1), ("improved", 3)])
def test_known_state_replanning_schedule(mode, replans):
    # known state, 12 steps: paper = one tree over the mission; improved = every 5 steps
    env = gym.make("bot_env/Scenario1-v0", horizon_steps=12)
    agent = QuantizedMDPPlanner(env, seed=0, config=PlannerConfig(mode=mode, quantizer=SMALL))
    episode_cost(env, agent, 0)
    assert len(agent.replan_times) == replans


def test_planner_config_validation():
    with pytest.raises(ConfigError, match=r"planner\.mode"):
        PlannerConfig.from_dict({"mode": "fast"})
    with pytest.raises(ConfigError, match="unknown key"):
        PlannerConfig.from_dict({"horizn": 5})
    cfg = PlannerConfig.from_dict({"mode": "paper", "horizon": 5, "quantizer": {"n_points": 50}})
    assert cfg.quantizer.n_points == 50 and cfg.horizon == 5
    with pytest.raises(ConfigError, match=r"planner\.terminal.*unless mode is 'improved'"):
        PlannerConfig(mode="olfc", terminal="open_loop")
    with pytest.raises(ConfigError, match=r"planner\.terminal"):
        PlannerConfig.from_dict({"mode": "improved", "terminal": "magic"})
    assert PlannerConfig().mode == "olfc"  # the default: open-loop feedback (measured best)


def reference_stage_cost(mission, window, chain, k, mode, cell_samples):
    """The stage costs of box k computed the plain way: every point, the (P, S) matrix and a
    bincount over the first ``cell_samples`` samples of each cell."""
    from agents.planning.lattice_mdp import cost_matrix

    shape = window.feasible[k].shape
    positions = window.positions[k]
    at_points = cost_matrix(mission, positions, chain.grids[k])
    if mode == "paper":
        return at_points.reshape((*shape, -1))
    cells = chain.cell_of_sample[:, k]
    m = chain.grids[k].shape[0]
    keep = np.concatenate([np.flatnonzero(cells == i)[:cell_samples] for i in range(m)])
    kept_cells = cells[keep]
    per_sample = cost_matrix(mission, positions, chain.samples[keep, k])
    counts = np.bincount(kept_cells, minlength=m).astype(float)
    n_pos = positions.shape[0]
    flat = (np.arange(n_pos)[:, None] * m + kept_cells[None, :]).ravel()
    sums = np.bincount(flat, weights=per_sample.ravel(), minlength=n_pos * m).reshape(n_pos, m)
    averaged = np.where(counts > 0, sums / np.maximum(counts, 1.0), at_points)
    return averaged.reshape((*shape, -1))


@pytest.mark.parametrize("mode", ["paper", "improved"])
@pytest.mark.parametrize("env_id", ["bot_env/Scenario2-v0", "bot_env/Scenario4-v0"])
def test_fast_stage_costs_equal_the_reference_at_every_feasible_point(mode, env_id):
    """The fused, feasible-only stage costs are the plain computation's values, to the bit."""
    from agents.planning.lattice_mdp import make_window, sample_trajectories
    from agents.planning.quantization import quantize_chain, time_to_go_scales

    env = gym.make(env_id)
    _, info = env.reset(seed=3)
    agent = QuantizedMDPPlanner(env, 3, PlannerConfig(mode=mode, quantizer=SMALL))
    m = agent.mission
    position = info["carrier_position"].copy()
    position[2] = 60.0  # near the surface: part of each box is infeasible
    window = make_window(m, position, int(info["time_index"]), 4)
    cov = np.broadcast_to(np.diag([4e5, 1.0, 4e5, 1.0]), (m.n_targets, 4, 4))
    rng = np.random.default_rng(0)
    samples = sample_trajectories(m, info["belief_mean"], cov, 4, 4000, rng)
    chain = quantize_chain(
        samples,
        SMALL,
        scales=time_to_go_scales(4, m.time_step, m.n_targets),
        transition_matrix=m.joint_transition(),
        seed=1,
    )
    for k in range(1, 5):
        fast = agent._stage_cost(window, chain, k)
        ref = reference_stage_cost(m, window, chain, k, mode, agent.config.cell_samples)
        feasible = window.feasible[k]
        assert not feasible.all()  # the test covers skipped points
        np.testing.assert_array_equal(fast[feasible], ref[feasible])
