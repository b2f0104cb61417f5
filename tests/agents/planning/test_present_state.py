"""The known-present-state reference: the planner deciding from the true present target state.

Issue 26, point 2: it splits the planner's regret against the oracle into the price of the
unknown future (reference - oracle) and the price of the estimate (planner - reference).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from helpers import run_actions

from agents.planning.planner import QuantizedMDPPlanner
from agents.planning.present_state import KnownPresentStatePlanner
from agents.registry import PRESENT_STATE_AGENT, PRIVILEGED_AGENTS, make_agent
from bot_env.envs.decision_view import DecisionView, decision_view
from bot_env.validation import ConfigError


def test_the_truth_view_is_the_true_state_now():
    env = gym.make("bot_env/Scenario3-v0", horizon_steps=3)
    agent = KnownPresentStatePlanner(env, seed=0)
    _, info = env.reset(seed=7)
    view = decision_view(info)
    present = agent.truth_view(view)
    truth = env.unwrapped.privileged().target_trajectories()[int(info["time_index"])]
    np.testing.assert_array_equal(present["belief_mean"], truth)
    assert not np.array_equal(view["belief_mean"], truth)  # the TMA mean is not the truth
    assert present["belief_cov"].shape == view["belief_cov"].shape
    assert not present["belief_cov"].any()
    assert present["belief_known"].all()
    for key in set(view) - {"belief_mean", "belief_cov", "belief_known"}:
        np.testing.assert_array_equal(present[key], view[key])


def test_with_a_known_state_it_decides_as_the_planner():
    """Scenarios 1-2 give the truth as the belief: the same seed makes the same decisions."""
    env = gym.make("bot_env/Scenario1-v0", horizon_steps=6)
    for seed in (0, 1):
        planner = QuantizedMDPPlanner(env, seed=seed)
        present = KnownPresentStatePlanner(env, seed=seed)
        assert run_actions(env, present, seed) == run_actions(env, planner, seed)


class _TruthFedPlanner(QuantizedMDPPlanner):
    """An independent construction: the planner fed a view rebuilt here from the truth."""

    def __init__(self, env: gym.Env, seed: int) -> None:
        super().__init__(env, seed)
        self._truth = env.unwrapped.privileged

    def act(self, observation, info):
        state = self._truth().target_trajectories()[int(info["time_index"])]
        values = {k: info[k] for k in info}
        values["belief_mean"] = state.copy()
        values["belief_cov"] = np.zeros((state.shape[0], 4, 4))
        values["belief_known"] = np.full(state.shape[0], True)
        return super().act(observation, DecisionView(values))


def test_with_tma_it_plans_from_the_truth_not_the_estimate():
    env = gym.make("bot_env/Scenario3-v0", horizon_steps=4)
    differs = False
    for seed in (0, 1, 2):
        present = run_actions(env, KnownPresentStatePlanner(env, seed=seed), seed)
        assert present == run_actions(env, _TruthFedPlanner(env, seed), seed)
        differs |= present != run_actions(env, QuantizedMDPPlanner(env, seed=seed), seed)
    assert differs, "the reference decided as the TMA planner on every seed"


def test_it_is_a_privileged_agent_of_the_registry():
    env = gym.make("bot_env/Scenario3-v0", horizon_steps=3)
    agent = make_agent(PRESENT_STATE_AGENT, env, seed=0)
    assert isinstance(agent, KnownPresentStatePlanner)
    assert agent.privileged and agent.name == PRESENT_STATE_AGENT
    assert PRESENT_STATE_AGENT in PRIVILEGED_AGENTS
    labelled = make_agent({"name": PRESENT_STATE_AGENT, "terminal_samples": 8}, env, seed=0)
    assert labelled.config.terminal_samples == 8
    with pytest.raises(ConfigError, match=r"mdp_present\.mode"):
        make_agent({"name": PRESENT_STATE_AGENT, "mode": "bogus"}, env, seed=0)


def test_it_needs_the_env_not_a_mission():
    env = gym.make("bot_env/Scenario3-v0", horizon_steps=3)
    with pytest.raises(TypeError, match="env: got Mission"):
        KnownPresentStatePlanner(env.unwrapped.mission, seed=0)
