"""Baselines on seeded episodes: statistical facts, never wall-clock times."""

import gymnasium as gym
import numpy as np
import pytest
from helpers import episode_cost

import bot_env  # noqa: F401
from agents.base import NoControl, RandomFeasible
from agents.baselines import (
    BestFixedDepth,
    CertaintyEquivalentMPC,
    ClairvoyantOracle,
    Greedy,
)

AGENTS = [NoControl, RandomFeasible, Greedy, BestFixedDepth, CertaintyEquivalentMPC]


@pytest.mark.parametrize(
    "env_id, seeds",
    [
        ("bot_env/Scenario1-v0", range(4)),
        ("bot_env/Scenario2-v0", range(2)),
        ("bot_env/Scenario4-v0", range(2)),
    ],
)
def test_oracle_bounds_every_agent_on_every_episode(env_id, seeds):
    env = gym.make(env_id)
    for seed in seeds:
        oracle = episode_cost(env, ClairvoyantOracle(env), seed)
        for cls in AGENTS:
            cost = episode_cost(env, cls(env, seed=seed), seed)
            assert oracle <= cost + 1e-9, (cls.name, seed, oracle, cost)


def test_oracle_is_marked_privileged_and_others_are_not():
    assert ClairvoyantOracle.privileged
    assert not any(cls.privileged for cls in AGENTS)


def test_planning_baselines_beat_random_in_scenario1():
    env = gym.make("bot_env/Scenario1-v0")
    seeds = range(20)
    rand = [episode_cost(env, RandomFeasible(env, seed=s), s) for s in seeds]
    mpc = [episode_cost(env, CertaintyEquivalentMPC(env), s) for s in seeds]
    greedy = [episode_cost(env, Greedy(env, seed=s), s) for s in seeds]
    diff = np.array(rand) - np.array(mpc)
    assert diff.mean() > 3 * diff.std(ddof=1) / np.sqrt(diff.size)  # paired, clearly positive
    assert np.mean(greedy) < np.mean(rand)


def test_agents_are_deterministic_given_seeds():
    env = gym.make("bot_env/Scenario3-v0")
    a = episode_cost(env, Greedy(env, seed=3), 5)
    b = episode_cost(env, Greedy(env, seed=3), 5)
    assert a == b


def test_sb3_evaluate_policy_scores_an_agent():
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    env = gym.make("bot_env/Scenario1-v0")
    agent = CertaintyEquivalentMPC(env)
    vec = DummyVecEnv([lambda: Monitor(env)])
    vec.seed(0)
    mean_reward, _ = evaluate_policy(agent, vec, n_eval_episodes=2)
    assert -1.0 < mean_reward / env.unwrapped.scenario.horizon_steps < -0.5


def test_agent_random_stream_is_not_the_envs_stream():
    """Env and agent get the same integer seed per episode; their generators must differ (an
    equal stream would reuse the episode's true noise in the agent's sampled futures), and
    the agent's must still be fixed by the seed."""
    env = gym.make("bot_env/Scenario1-v0")
    env.reset(seed=7)
    env_draws = env.unwrapped.np_random.random(8)
    fresh_env_draws = np.random.default_rng(7).random(8)
    agent_draws = RandomFeasible(env, 7).rng.random(8)
    assert not np.allclose(agent_draws, fresh_env_draws)
    assert not np.allclose(agent_draws, env_draws)
    assert np.array_equal(agent_draws, RandomFeasible(env, 7).rng.random(8))
