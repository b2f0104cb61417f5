"""The agent-env seam: agents decide from (observation, decision view) and never the truth.

The truth-swap test runs every agent twice on the same seeds; in the second run the env's true
target states (past and future, in the env and in its record) are replaced by garbage while the
agent decides, and restored before the env steps. A fair agent decides the same; the oracle,
which reads the truth through ``env.privileged()``, does not - so the test can fail.
"""

from __future__ import annotations

import contextlib

import gymnasium as gym
import numpy as np
import pytest
from helpers import ROOT

import bot_env  # noqa: F401
from agents.experiments.evaluation import run_episode
from agents.registry import make_agent
from bot_env.envs.decision_info import (
    DECISION_KEYS,
    DecisionInfoNotFound,
    decision_view,
    latest_decision_info,
)

SMALL_MDP = {"quantizer": {"n_points": 30, "n_runs": 3000}}
FAIR = [
    "no_control",
    "random",
    "greedy",
    "best_fixed_depth",
    "ce_mpc",
    {"name": "mdp", "terminal_samples": 16},  # the default: open-loop feedback
    {"name": "mdp_window", **SMALL_MDP},
    {"name": "mdp_terminal", **SMALL_MDP, "terminal_samples": 16},
    {"name": "mdp_paper", **SMALL_MDP},
    {"name": "open_loop", "n_samples": 16},
    {"name": "rollout", "base": "ce", "n_samples": 8},
]


def _rl(env_id: str) -> list[str]:
    short = env_id.replace("/", "_")
    return [
        f"{algo}:{ROOT / 'models' / algo / short / '0.zip'}"
        for algo in ("ppo", "dqn", "maskable_ppo")
    ]


def _rollout_rl(env_id: str) -> dict:
    """Rollout over the committed MaskablePPO model: its branches start from the belief."""
    return {"name": "rollout", "base": _rl(env_id)[2], "n_samples": 4}


class TruthSwap:
    """Replace everything an env holds of the truth by garbage while an agent decides.

    The true target states (past and future), the episode's future measurement noise and
    detection draws, and the record's truth-derived rows (targets, losses, costs, detections)
    are garbled on entry and restored on exit, before the env steps.
    """

    TRUTH = ("_targets", "_meas_noise", "_detect_draws")
    ROWS = ("targets", "cw", "cs", "cost", "detected", "counter_detected")

    def __init__(self, env: gym.Env) -> None:
        self.base = env.unwrapped
        self.rng = np.random.default_rng(12345)

    def __enter__(self) -> None:
        b = self.base
        self.saved = {k: getattr(b, k).copy() for k in self.TRUTH}
        for k in self.TRUTH:
            garbage = self.rng.normal(0.0, 3e4, getattr(b, k).shape)
            getattr(b, k)[:] = garbage.astype(getattr(b, k).dtype)
        rows = b._recorder._rows
        self.saved_rows = {k: list(rows[k]) for k in self.ROWS}
        for k in self.ROWS:
            rows[k] = [self.rng.normal(0.0, 3e4, np.shape(r)) for r in rows[k]]

    def __exit__(self, *exc) -> None:
        for k, v in self.saved.items():
            getattr(self.base, k)[:] = v
        self.base._recorder._rows.update(self.saved_rows)


def decisions(env: gym.Env, spec, seed: int, swap: bool, via_predict: bool = False) -> list[int]:
    """The actions of one episode; with ``swap``, the truth is garbage while the agent decides;
    with ``via_predict``, the agent is called through SB3's ``predict(observation)``."""
    agent = make_agent(spec, env, seed)
    obs, info = env.reset(seed=seed)
    actions, done, start = [], False, True
    while not done:
        with TruthSwap(env) if swap else contextlib.nullcontext():
            if via_predict:
                a = int(agent.predict(obs, episode_start=np.array([start]))[0])
            else:
                a = agent.decide(obs, info)  # the raw info: decide keeps its decision view
        start = False
        actions.append(a)
        obs, _, term, trunc, info = env.step(a)
        done = term or trunc
    return actions


@pytest.mark.filterwarnings("ignore:BOTEnv.*infeasible")  # PPO and DQN act unmasked
@pytest.mark.parametrize(
    ("env_id", "horizon"),
    [
        ("bot_env/Scenario1-v0", 12),
        ("bot_env/Scenario2-v0", 8),
        ("bot_env/Scenario3-v0", 6),
        ("bot_env/Scenario4-v0", 6),
    ],
)
def test_swapping_the_truth_changes_no_fair_decision(env_id, horizon):
    env = gym.make(env_id, horizon_steps=horizon)
    for k, spec in enumerate(FAIR + _rl(env_id) + [_rollout_rl(env_id)]):
        seed = 5 + k % 2
        reference = decisions(env, spec, seed, swap=False)
        assert reference == decisions(env, spec, seed, swap=True), spec
        if k % 3 == 0:  # SB3's predict path, with the truth garbled too
            assert reference == decisions(env, spec, seed, swap=True, via_predict=True), spec
    # the test can fail: the oracle reads the truth, and its plan changes
    changed = [
        decisions(env, "oracle", s, swap=False) != decisions(env, "oracle", s, swap=True)
        for s in (5, 6)
    ]
    assert any(changed)


def test_the_decision_view_holds_only_decision_keys_read_only():
    env = gym.make("bot_env/Scenario3-v0", horizon_steps=3)
    _, info = env.reset(seed=0)
    view = decision_view(info)
    assert set(view) <= set(DECISION_KEYS)
    assert {"cost", "cost_terms", "signal_excess", "counter_detected"}.isdisjoint(view)
    with pytest.raises(TypeError):
        view["action_mask"] = None  # a read-only mapping
    with pytest.raises(ValueError, match="read-only"):
        view["belief_mean"][0, 0] = 0.0
    assert info["belief_mean"].flags.writeable  # the env's own info is untouched


def test_sb3_evaluate_policy_scores_any_agent_on_any_env_instance():
    """An agent built on one env is scored by SB3's evaluate_policy on another instance,
    deciding from the observations it is given, exactly as in our own episode loop."""
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    built_on = gym.make("bot_env/Scenario3-v0", horizon_steps=5)
    for spec in ["greedy", {"name": "mdp", **SMALL_MDP}, _rl("bot_env/Scenario3-v0")[2]]:
        for seed in (3, 4):
            other = gym.make("bot_env/Scenario3-v0", horizon_steps=5)
            vec = DummyVecEnv([lambda other=other: Monitor(other)])
            vec.seed(seed)
            agent = make_agent(spec, built_on, seed)
            rewards, _ = evaluate_policy(agent, vec, n_eval_episodes=1, return_episode_rewards=True)
            ours = run_episode(
                gym.make("bot_env/Scenario3-v0", horizon_steps=5),
                make_agent(spec, built_on, seed),
                seed,
            )
            assert rewards[0] == pytest.approx(-0.01 * ours.mean_cost * ours.steps, rel=1e-6)


def test_an_unknown_observation_is_a_clear_error():
    env = gym.make("bot_env/Scenario1-v0")
    obs, _ = env.reset(seed=0)
    agent = make_agent("greedy", env)
    with pytest.raises(DecisionInfoNotFound, match="no bot_env env of this process"):
        agent.predict(obs + 1.0)
    assert latest_decision_info(obs)["time_index"] == 0


def test_publishers_hold_no_env():
    """What the lookup searches holds copies of an observation and a view, not the env."""
    from bot_env.envs import decision_info

    env = gym.make("bot_env/Scenario3-v0", horizon_steps=2)  # a random start: a unique obs
    obs, _ = env.reset(seed=123)
    assert latest_decision_info(obs)["time_index"] == 22
    for pub in list(decision_info._PUBLISHERS):
        assert set(pub.__slots__) == {"__weakref__", "obs", "order", "view"}
        assert pub.obs is None or isinstance(pub.obs, np.ndarray)
        assert pub.view is None or set(pub.view) <= set(DECISION_KEYS)
    env.close()  # a closed env is no longer found
    with pytest.raises(DecisionInfoNotFound):
        latest_decision_info(obs)


def test_equal_observations_resolve_to_the_env_stepped_last():
    """Scenario 1 starts every episode with the same observation; envs of different lengths
    then differ only in their info: predict decides with the env that was reset last."""
    short = gym.make("bot_env/Scenario1-v0", horizon_steps=5)
    long = gym.make("bot_env/Scenario1-v0", horizon_steps=30)
    obs_short, _ = short.reset(seed=0)
    obs_long, _ = long.reset(seed=0)
    np.testing.assert_array_equal(obs_short, obs_long)
    assert latest_decision_info(obs_long)["steps_remaining"] == 30
    short.reset(seed=1)
    assert latest_decision_info(obs_short)["steps_remaining"] == 5
