"""Rollout over a committed RL policy: its simulated branches, options and improvement property."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from helpers import ROOT, episode_cost

import bot_env  # noqa: F401
from agents.planning.policy_rollout import LearnedPolicy, PolicyBranches, sample_futures
from agents.registry import make_agent
from bot_env.envs.decision_view import decision_view
from bot_env.sim import BranchState, Simulator, prefix_positions
from bot_env.validation import ConfigError

SEEDS = range(1000, 1020)  # tuning seeds: below the comparison's 5000-5099


def model(env_id: str, algo: str = "maskable_ppo") -> str:
    return f"{algo}:{ROOT / 'models' / algo / env_id.replace('/', '_') / '0.zip'}"


def replay(env, seed: int, actions: list[int]):
    """Reset ``env`` with ``seed`` and apply ``actions``; the last (obs, info)."""
    obs, info = env.reset(seed=seed)
    for a in actions:
        obs, _, _, _, info = env.step(a)
    return obs, info


@pytest.mark.parametrize("env_id", ["bot_env/Scenario3-v0", "bot_env/Scenario4-v0"])
def test_a_branch_with_the_true_future_repeats_the_episode_bit_for_bit(env_id):
    """Started from the carrier's state with the env's own future (targets, noise, draws), a
    branch of the first move ``a`` followed by the policy is the env's episode of ``a`` then
    the policy: the same observations, masks and costs at every step, for two moves."""
    env = gym.make(env_id, horizon_steps=9)
    base = env.unwrapped
    spec = model(env_id)
    policy = LearnedPolicy(base.mission, spec)
    rl = make_agent(spec, env)
    seed, before = 1003, [12, 22]  # two controlled steps, then branch
    obs, info = replay(env, seed, before)
    view = decision_view(info)
    t0, r = int(view["time_index"]), int(view["steps_remaining"])
    truth = base.privileged().target_trajectories()[t0 : t0 + r + 1]
    truth_state = base.sim.state  # the env's own streams (test only)
    noise = truth_state.meas_noise[0, t0 + 1 : t0 + r + 1].copy()
    draws = truth_state.detect_draws[0, t0 + 1 : t0 + r + 1].copy()
    state = BranchState.from_decision(view, truth_state.carrier_prev[0])
    first = np.flatnonzero(view["action_mask"])[[0, -1]]
    sim = Simulator(base.mission, 2)
    rows = np.arange(2)
    sim.start_branches(state, np.stack([truth] * 2), np.stack([noise] * 2), np.stack([draws] * 2))
    b_obs, _ = sim.observation(rows)
    np.testing.assert_array_equal(b_obs[0], obs)  # the present, rebuilt from the belief
    np.testing.assert_array_equal(sim.state.mask[0], info["action_mask"])
    totals = []
    for j, a in enumerate(first.tolist()):
        obs, info = replay(env, seed, before)
        acts, real_costs, k = np.array(first), [], 0
        sim.start_branches(
            state, np.stack([truth] * 2), np.stack([noise] * 2), np.stack([draws] * 2)
        )
        act, done = a, False
        while not done:
            obs, _, done, _, info = env.step(act)
            out = sim.step(rows, acts)
            b_obs, _ = sim.observation(rows)
            real_costs.append(info["cost"])
            np.testing.assert_array_equal(b_obs[j], obs, err_msg=f"move {a}, step {k}")
            np.testing.assert_array_equal(sim.state.mask[j], info["action_mask"])
            b_done = sim.state.controlled[j] >= base.scenario.horizon_steps
            assert out.cost[j] == info["cost"] and b_done == done
            assert sim.tma.reinitializations[j].sum() == 0  # the exactness condition
            if not done:
                act = rl.decide(obs, info)
                acts = policy.actions(b_obs, sim.state.mask)
                assert acts[j] == act
            k += 1
        assert info["tma_reinitializations"].sum() == 0
        totals.append(sum(real_costs))
    # PolicyBranches (the agent's engine) gives the same totals
    branches = PolicyBranches(base.mission, policy)
    got, own = branches.costs(state, first, truth[None], noise[None], draws[None])
    assert own == rl.decide(*replay(env, seed, before))
    np.testing.assert_array_equal(got[:, 0], totals)


def test_the_agent_remembers_its_previous_position_exactly():
    env = gym.make("bot_env/Scenario3-v0", horizon_steps=4)
    base = env.unwrapped
    agent = make_agent(
        {"name": "rollout", "base": model("bot_env/Scenario3-v0"), "n_samples": 2}, env
    )
    obs, info = env.reset(seed=3)
    t0 = int(info["time_index"])
    carrier = base.privileged().episode_record().carrier  # one row per recorded time
    np.testing.assert_array_equal(prefix_positions(base.mission, t0), carrier[: t0 + 1])
    done = False
    while not done:
        np.testing.assert_array_equal(
            agent.previous_position(decision_view(info)), base.sim.state.carrier_prev[0]
        )
        obs, _, done, _, info = env.step(agent.decide(obs, info))


def test_sampled_futures_follow_the_belief_given_the_tonal_frequency():
    env = gym.make("bot_env/Scenario3-v0")
    mission = env.unwrapped.mission
    _, info = env.reset(seed=1001)
    view = decision_view(info)
    futures = sample_futures(mission, view, 4000, np.random.default_rng(0))
    assert futures.shape == (4000, int(view["steps_remaining"]) + 1, 1, 4)
    mu, p = view["tma_mean"][0], view["tma_cov"][0]
    gain = p[:4, 4] / p[4, 4]
    want = mu[:4] + gain * (mission.scenario.targets[0].tonal_frequency - mu[4])
    want_cov = p[:4, :4] - np.outer(gain, p[4, :4])
    got = futures[:, 0, 0]
    se = np.sqrt(np.diag(want_cov) / got.shape[0])
    assert np.all(np.abs(got.mean(axis=0) - want) < 5 * se)
    np.testing.assert_allclose(np.cov(got.T), want_cov, rtol=0.15, atol=1e-9)
    # then the motion model: the last state is the first carried R steps (plus small noise)
    again = sample_futures(mission, view, 4000, np.random.default_rng(0))
    np.testing.assert_array_equal(futures, again)  # seeded


def test_rollout_rl_options_and_determinism():
    env_id = "bot_env/Scenario3-v0"
    env = gym.make(env_id, horizon_steps=3)
    m = model(env_id)
    with pytest.raises(ConfigError, match=r"rollout\.model"):
        make_agent({"name": "rollout", "base": "rl"}, env)  # no model
    with pytest.raises(ConfigError, match=r"rollout\.model"):
        make_agent({"name": "rollout", "base": "ce", "model": m}, env)  # model without rl
    with pytest.raises(ConfigError, match=r"rollout\.model.*recurrent"):
        make_agent({"name": "rollout", "base": "rl", "model": "recurrent_ppo:x.zip"}, env)
    with pytest.raises(ConfigError, match=r"rollout\.model"):
        make_agent({"name": "rollout", "base": "rl", "model": "psychic:x.zip"}, env)
    with pytest.raises(ConfigError, match="model"):  # a model of another scenario
        make_agent({"name": "rollout", "base": model("bot_env/Scenario4-v0")}, env)
    with pytest.raises(ConfigError, match="model"):  # no such file
        make_agent({"name": "rollout", "base": "rl", "model": "ppo:nowhere/0.zip"}, env)
    for spec in (
        {"name": "rollout", "base": "rl", "model": m, "n_samples": 4},
        {"name": "rollout", "base": model(env_id, "ppo"), "n_samples": 4},
    ):
        a = episode_cost(env, make_agent(spec, env, 2), 2)
        b = episode_cost(env, make_agent(spec, env, 2), 2)
        assert a == b and np.isfinite(a)


@pytest.mark.slow
def test_rollout_is_no_worse_than_its_rl_base_on_20_paired_seeds():
    """Rollout (16 futures, margin 2) over MaskablePPO against MaskablePPO, scenario 3 cut to
    10 controlled steps, 20 paired seeds: no worse than the base by more than 0.25 dB/step,
    with 95% confidence (measured: -0.08 +- 0.12 se; the improvement itself is not significant
    at this size, see docs/benchmarks.md)."""
    env_id = "bot_env/Scenario3-v0"
    env = gym.make(env_id, horizon_steps=10)
    m = model(env_id)
    rollout = {"name": "rollout", "base": m, "n_samples": 16, "margin": 2.0}
    diff = np.array(
        [
            episode_cost(env, make_agent(rollout, env, s), s)
            - episode_cost(env, make_agent(m, env, s), s)
            for s in SEEDS
        ]
    )
    upper = diff.mean() + 1.729 * diff.std(ddof=1) / np.sqrt(diff.size)  # one-sided 95%, t(19)
    assert upper < 0.25, (diff.mean(), upper)


def test_branch_start_checks_its_input_and_repairs_a_bad_covariance():
    env = gym.make("bot_env/Scenario3-v0", horizon_steps=3)
    base = env.unwrapped
    _, info = env.reset(seed=0)
    view = decision_view(info)
    t0 = int(view["time_index"])
    state = BranchState.from_decision(view, prefix_positions(base.mission, t0)[t0 - 1])
    sim = Simulator(base.mission, 2)
    targets, noise, draws = np.zeros((2, 4, 1, 4)), np.zeros((2, 3, 1, 2)), np.zeros((2, 3, 1))
    with pytest.raises(ConfigError, match="targets"):
        sim.start_branches(state, targets[:, :3], noise, draws)
    with pytest.raises(ConfigError, match="steps_remaining"):
        sim.start_branches(
            BranchState(t0, 0, state.carrier_position, state.carrier_previous),
            *[targets, noise, draws],
        )
    bad = np.array(state.tma_cov)
    bad[0, 0, 0] = -1.0  # no sigma points: TargetTracker.set_state's fallback
    broken = BranchState(
        t0,
        3,
        state.carrier_position,
        state.carrier_previous,
        state.tma_mean,
        bad,
        state.tma_initialized,
    )
    sim.start_branches(broken, targets, noise, draws)
    assert sim.tma.initialized.all()
    np.testing.assert_array_equal(sim.tma.mean[:, 0], np.stack([state.tma_mean[0]] * 2))
