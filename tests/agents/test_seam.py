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
from agents.base import PerEnvAgents, decision_views
from agents.experiments.evaluation import run_episode
from agents.registry import make_agent
from bot_env.envs.decision_view import DECISION_KEYS, OBSERVATION_KEY, decision_view
from bot_env.envs.vector_env import BOTVectorEnv
from bot_env.validation import ConfigError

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

    TRUTH = ("targets", "meas_noise", "detect_draws")
    ROWS = ("targets", "cw", "cs", "cost", "detected", "counter_detected")

    def __init__(self, env: gym.Env) -> None:
        self.base = env.unwrapped
        self.rng = np.random.default_rng(12345)

    def __enter__(self) -> None:
        b, s = self.base, self.base.sim.state
        self.saved = {k: getattr(s, k).copy() for k in self.TRUTH}
        for k in self.TRUTH:
            garbage = self.rng.normal(0.0, 3e4, getattr(s, k).shape)
            getattr(s, k)[:] = garbage.astype(getattr(s, k).dtype)
        rows = b._recorder._rows
        self.saved_rows = {k: list(rows[k]) for k in self.ROWS}
        for k in self.ROWS:
            rows[k] = [self.rng.normal(0.0, 3e4, np.shape(r)) for r in rows[k]]

    def __exit__(self, *exc) -> None:
        for k, v in self.saved.items():
            getattr(self.base.sim.state, k)[:] = v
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


def test_a_view_pickles_read_only():
    import pickle

    env = gym.make("bot_env/Scenario3-v0", horizon_steps=3)
    obs, _ = env.reset(seed=0)
    view = env.unwrapped.decision_view()
    np.testing.assert_array_equal(view[OBSERVATION_KEY], obs)
    again = pickle.loads(pickle.dumps(view))
    assert set(again) == set(view)
    with pytest.raises(ValueError, match="read-only"):
        again["belief_cov"][0, 0, 0] = 1.0


S3_PLANNER = {"name": "mdp", "terminal_samples": 16}


def _make_s3(horizon: int = 5):
    # "module:id": a SubprocVecEnv's worker imports bot_env (which registers the ids) first
    return lambda: gym.make("bot_env:bot_env/Scenario3-v0", horizon_steps=horizon)


def _sb3_actions(venv, spec, seed: int) -> list[int]:
    """One episode through SB3's VecEnv API, the agent deciding through ``predict``."""
    agent = make_agent(spec, venv, seed)
    venv.seed(seed)
    obs = venv.reset()
    actions, done, start = [], False, np.array([True])
    while not done:
        action, _ = agent.predict(obs, episode_start=start)
        actions.append(int(action[0]))
        obs, _, dones, _ = venv.step(action)
        done, start = bool(dones[0]), np.array([False])
    return actions


def _native_actions(spec, seed: int) -> list[int]:
    """One episode of a BOTVectorEnv of one env (gymnasium's VectorEnv API)."""
    venv = BOTVectorEnv("scenario3", num_envs=1, horizon_steps=5)
    agent = make_agent(spec, venv, seed)
    obs, _ = venv.reset(seed=seed)
    actions, done = [], False
    while not done:
        action, _ = agent.predict(obs)
        actions.append(int(action[0]))
        obs, _, term, trunc, _ = venv.step(action)
        done = bool(term[0] or trunc[0])
    return actions


@pytest.mark.filterwarnings("ignore:BOTEnv.*infeasible")
def test_model_based_agents_decide_the_same_in_every_setup():
    """The planner, the greedy agent and a committed MaskablePPO model play the same episode
    in a plain env, DummyVecEnv, SubprocVecEnv, behind VecNormalize and in BOTVectorEnv: each
    reads its decision view from the env it acts in, and the raw observation in it."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

    seed = 7
    specs = [S3_PLANNER, "greedy", _rl("bot_env/Scenario3-v0")[2]]
    subproc = SubprocVecEnv([_make_s3()])
    try:
        for spec in specs:
            plain = decisions(_make_s3()(), spec, seed, swap=False, via_predict=True)
            assert len(plain) == 5
            assert plain == decisions(_make_s3()(), spec, seed, swap=False), spec
            assert plain == _sb3_actions(DummyVecEnv([_make_s3()]), spec, seed), spec
            assert plain == _sb3_actions(subproc, spec, seed), spec
            normalized = VecNormalize(DummyVecEnv([_make_s3()]), norm_obs=True, norm_reward=True)
            assert plain == _sb3_actions(normalized, spec, seed), spec
            assert plain == _native_actions(spec, seed), spec
    finally:
        subproc.close()


def test_sb3_evaluate_policy_runs_the_planner_in_a_subprocess_env():
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import SubprocVecEnv, VecMonitor

    seed = 4
    venv = VecMonitor(SubprocVecEnv([_make_s3()]))
    try:
        venv.seed(seed)
        agent = make_agent(S3_PLANNER, venv, seed)
        rewards, _ = evaluate_policy(agent, venv, n_eval_episodes=1, return_episode_rewards=True)
    finally:
        venv.close()
    env = _make_s3()()
    ours = run_episode(env, make_agent(S3_PLANNER, env, seed), seed)
    assert rewards[0] == pytest.approx(-0.01 * ours.mean_cost * ours.steps, rel=1e-6)


def test_per_env_agents_play_each_env_as_the_single_env_does():
    seed, n = 11, 3
    venv = BOTVectorEnv("scenario3", num_envs=n, horizon_steps=4)
    policy = PerEnvAgents([make_agent("greedy", venv, seed + i) for i in range(n)], venv)
    obs, _ = venv.reset(seed=seed)
    actions = []
    for _ in range(4):
        action, _ = policy.predict(obs, episode_start=None)
        actions.append(action.tolist())
        obs, *_ = venv.step(action)
    for i in range(n):
        single = decisions(_make_s3(4)(), "greedy", seed + i, swap=False)
        assert [row[i] for row in actions] == single
    with pytest.raises(ConfigError, match="one per env"):
        PerEnvAgents([make_agent("greedy", venv, 0)], venv)


def test_an_agent_reads_the_env_it_acts_in():
    """Two envs that return the same observation with different information: each agent reads
    its own env (the registry this replaced took the env stepped last)."""
    short = gym.make("bot_env/Scenario1-v0", horizon_steps=5)
    long = gym.make("bot_env/Scenario1-v0", horizon_steps=30)
    obs_short, _ = short.reset(seed=0)
    obs_long, _ = long.reset(seed=0)
    np.testing.assert_array_equal(obs_short, obs_long)
    on_short, on_long = make_agent("greedy", short), make_agent("greedy", long)
    short.reset(seed=1)
    assert on_long.present_view()["steps_remaining"] == 30
    assert on_short.present_view()["steps_remaining"] == 5
    assert decision_views(long)[0]["steps_remaining"] == 30


def test_an_unbound_agent_says_how_to_bind():
    env = gym.make("bot_env/Scenario1-v0")
    obs, _ = env.reset(seed=0)
    agent = make_agent("greedy", env.unwrapped.mission)
    with pytest.raises(ConfigError, match=r"agent\.bind\(env\)"):
        agent.predict(obs)
    assert agent.bind(env).predict(obs)[0] == make_agent("greedy", env).predict(obs)[0]
    other = gym.make("bot_env/Scenario2-v0")
    with pytest.raises(ConfigError, match="scenario"):
        agent.bind(other)
