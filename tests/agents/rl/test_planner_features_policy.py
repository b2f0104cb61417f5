"""The ``maskable_ppo_planner`` row: models trained on the planner's observation features.

Such a model acts in the default envs of the evaluations (``bot eval``, ``bot compare``): the
agent appends the features itself, from the mission and the decision view. Checked here: its
observation equals the planner-features env's bit for bit at every step (scenarios 1 and 3);
a tiny trained model takes, through the evaluation path on the default env, the actions it
takes driven directly on the planner-features env; the manifest gives it a row of its own.
"""

from __future__ import annotations

import json
import re
import shutil
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import bot_env  # noqa: F401
from agents.experiments.evaluation import play_episode
from agents.experiments.experiment import load_experiment
from agents.experiments.manifest import rl_specs, training_seed_ranges
from agents.registry import make_agent
from agents.rl.algorithms import algo_class
from agents.rl.hyperparameters import EVAL_SEED_OFFSET
from agents.rl.model_files import file_hashes
from agents.rl.model_loading import UncheckedModelWarning, check_model, with_features
from agents.rl.policy import RLAgent
from agents.rl.run_records import model_run_record
from bot_env.sim.observation import observation_space
from bot_env.validation import ConfigError

S1, S3 = "bot_env/Scenario1-v0", "bot_env/Scenario3-v0"
PLANNER = {"observation_features": "planner"}
STEPS = 2048  # one rollout of configs/agents/maskable_ppo.yaml (8 envs x 256 steps)


def _untrained(env_id: str, folder: Path, env_kwargs: dict | None, name: str = "model") -> Path:
    """An untrained MaskablePPO saved with a run.json (trained without VecNormalize)."""
    folder.mkdir(parents=True, exist_ok=True)
    env = gym.make(env_id, **(env_kwargs or {}))
    model = algo_class("maskable_ppo")("MlpPolicy", env, seed=0, device="cpu")
    path = folder / f"{name}.zip"
    model.save(path)
    run = {"algo": "maskable_ppo", "env": env_id, "seed": 0, "n_envs": 1, "normalize": False}
    if env_kwargs is not None:
        run["env_kwargs"] = env_kwargs
    (folder / "run.json").write_text(json.dumps(run))
    return path


@pytest.fixture(scope="module")
def planner_run(tmp_path_factory) -> Path:
    """A tiny maskable_ppo_planner run of scenario 1 (``train`` as train_baselines calls it)."""
    from agents.rl.train import train

    out = tmp_path_factory.mktemp("runs")
    run = train(
        "maskable_ppo", S1, STEPS, 1, out, progress=False, env_kwargs=PLANNER, tensorboard_log=False
    )
    return run / "model.zip"


@pytest.fixture(scope="module")
def models(planner_run, tmp_path_factory) -> Path:
    """A models folder as train_baselines writes it: a maskable_ppo and a variant's record."""
    root = tmp_path_factory.mktemp("models")
    records = []
    planner_dir = root / "maskable_ppo_planner" / "bot_env_Scenario1-v0"
    planner_dir.mkdir(parents=True)
    shutil.copy(planner_run, planner_dir / "1.zip")
    shutil.copy(planner_run.parent / "vecnormalize.pkl", planner_dir / "1.vecnormalize.pkl")
    info = json.loads((planner_run.parent / "run.json").read_text())
    records.append(
        {
            "name": "maskable_ppo_planner",
            **info,
            "model": "maskable_ppo_planner/bot_env_Scenario1-v0/1.zip",
            **file_hashes(planner_dir / "1.zip", planner_dir / "1.vecnormalize.pkl"),
        }
    )
    plain = _untrained(S1, root / "scratch", None)
    plain_dir = root / "maskable_ppo" / "bot_env_Scenario1-v0"
    plain_dir.mkdir(parents=True)
    shutil.copy(plain, plain_dir / "0.zip")
    records.append(
        {
            "algo": "maskable_ppo",
            "env": S1,
            "env_kwargs": {},
            "seed": 0,
            "n_envs": 1,
            "normalize": False,
            "timesteps": 64,
            "wall_time_s": 0.0,
            "model": "maskable_ppo/bot_env_Scenario1-v0/0.zip",
            **file_hashes(plain_dir / "0.zip", None),
        }
    )
    (root / "manifest.json").write_text(json.dumps(records))
    return root


# ------------------------------------------------------------ (a) the observation, bit for bit


@pytest.mark.parametrize("env_id", [S1, S3])
def test_the_agent_side_observation_is_the_planner_envs_bit_for_bit(env_id, tmp_path):
    path = _untrained(env_id, tmp_path / "run", PLANNER)
    env, planner_env = gym.make(env_id), gym.make(env_id, observation_features="planner")
    agent = make_agent(f"maskable_ppo:{path}", env)
    assert isinstance(agent, RLAgent) and agent.observation_features == "planner"
    rng = np.random.default_rng(4)
    for seed in (11, 12):
        obs, info = env.reset(seed=seed)
        want, want_info = planner_env.reset(seed=seed)
        steps = 0
        while True:
            got = agent.model_observation(obs, info)
            assert got.dtype == want.dtype == np.float32 and got.shape == want.shape
            assert np.array_equal(got, want), f"{env_id} seed {seed}, step {steps}"
            assert np.array_equal(obs, want[: obs.size])  # the rest is unchanged
            action = int(rng.choice(np.flatnonzero(info["action_mask"])))
            obs, _, term, trunc, info = env.step(action)
            want, _, _, _, want_info = planner_env.step(action)
            steps += 1
            if term or trunc:
                got = agent.model_observation(obs, info)  # the last one too (mask all True)
                assert np.array_equal(got, want), f"{env_id} seed {seed}, last"
                break
        assert steps == env.unwrapped.scenario.horizon_steps
    # the features are not a copy of the default observation
    assert not np.allclose(got[obs.size :], 0.0)


def test_the_extended_space_is_the_planner_envs(tmp_path):
    for env_id in (S1, S3):
        env = gym.make(env_id, observation_features="planner")
        base = gym.make(env_id)
        assert with_features(base.observation_space, "planner", base.action_space) == (
            env.observation_space
        )
    k, a = 1, gym.make(S1).action_space.n
    assert with_features(observation_space(k), None, gym.spaces.Discrete(a)) == (
        observation_space(k)
    )


# ------------------------------------------------------------ (b) the same actions


def _direct_actions(model_path: Path, env_id: str, seed: int) -> list[int]:
    """The model driven on the planner-features env itself, normalized by SB3's VecNormalize."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    model = algo_class("maskable_ppo").load(model_path, device="cpu")
    env = gym.make(env_id, observation_features="planner")
    venv = VecNormalize.load(
        str(model_path.parent / "vecnormalize.pkl"), DummyVecEnv([lambda: env])
    )
    venv.training = False
    obs, _ = env.reset(seed=seed)
    actions, done = [], False
    while not done:
        normed = venv.normalize_obs(obs)
        action, _ = model.predict(
            normed, deterministic=True, action_masks=env.unwrapped.action_masks()
        )
        actions.append(int(action))
        obs, _, term, trunc, _ = env.step(int(action))
        done = term or trunc
    return actions


def test_a_trained_model_acts_on_the_default_env_as_on_the_planner_env(planner_run, models):
    record = model_run_record(planner_run)
    assert record is not None and record.observation_features == "planner"
    env = gym.make(S1)  # the evaluations' env: the default observation
    spec = rl_specs(models, ["maskable_ppo_planner"], S1)["maskable_ppo_planner"][0]["spec"]
    moved = False
    for model_spec in (f"maskable_ppo:{planner_run}", spec):  # run.json, manifest record
        for seed in (3, 4):
            agent = make_agent(model_spec, env, seed)
            assert agent.observation_features == "planner"
            _, rec = play_episode(env, agent, seed)
            got = rec.requested_action[rec.controlled].tolist()
            assert got == _direct_actions(planner_run, S1, seed)
            moved |= len(set(got)) > 1
    assert moved  # the policy does depend on its input
    # the env-free check of bot eval agrees
    assert check_model("maskable_ppo", planner_run, S1).observation_features == "planner"


def test_predict_finds_the_decision_view_or_says_why(planner_run):
    env = gym.make(S1)
    agent = make_agent(f"maskable_ppo:{planner_run}", env, 0)
    obs, info = env.reset(seed=5)
    for _ in range(4):
        action, _ = agent.predict(obs)
        assert action == agent.decide(obs, info)
        obs, _, _, _, info = env.step(action)
    batch, _ = agent.predict(obs[None], episode_start=np.array([False]))
    assert batch.tolist() == [agent.decide(obs, info)]
    # bound to its env, it decides from the env's raw observation (a normalized one is ignored)
    assert agent.predict(obs + 7.0)[0] == agent.decide(obs, info)
    unbound = RLAgent(env.unwrapped.mission, planner_run, "maskable_ppo")
    with pytest.raises(ConfigError, match="bind"):
        unbound.predict(obs)
    # an env that gives the features itself: its observation is used as it is
    planner_env = gym.make(S1, observation_features="planner")
    full, full_info = planner_env.reset(seed=5)
    mission_agent = RLAgent(env.unwrapped.mission, planner_run, "maskable_ppo")
    assert mission_agent.observation_features == "planner"
    assert np.array_equal(mission_agent.model_observation(full, full_info), full)
    direct = RLAgent(planner_env, planner_run, "maskable_ppo")
    assert direct.observation_features is None and direct.features is None
    first, first_info = env.reset(seed=5)
    assert direct.decide(full, full_info) == mission_agent.decide(first, first_info)


def test_sb3_evaluate_policy_scores_it_on_the_default_env(planner_run):
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

    env = gym.make(S1)
    venv = VecMonitor(DummyVecEnv([lambda: gym.make(S1)]))
    agent = make_agent(f"maskable_ppo:{planner_run}", venv, 6)
    venv.seed(6)
    rewards, lengths = evaluate_policy(agent, venv, n_eval_episodes=1, return_episode_rewards=True)
    _, rec = play_episode(env, make_agent(f"maskable_ppo:{planner_run}", env, 6), 6)
    scale = env.unwrapped.scenario.reward_scale
    assert lengths == [int(rec.controlled.sum())]
    assert rewards[0] == pytest.approx(-scale * float(rec.cost[rec.controlled].sum()), rel=1e-6)


def test_a_model_whose_record_disagrees_with_its_space_is_refused(planner_run, tmp_path):
    # the planner model with a run record that names the default observation
    run = tmp_path / "default_record"
    shutil.copytree(planner_run.parent, run, ignore=shutil.ignore_patterns("tb"))
    info = json.loads((run / "run.json").read_text())
    info["env_kwargs"] = {}
    (run / "run.json").write_text(json.dumps(info))
    with pytest.raises(
        ConfigError, match=r"its observation space is Box\(18,\) float32, the env.s Box\(13,\)"
    ):
        make_agent(f"maskable_ppo:{run / 'model.zip'}", gym.make(S1))
    # a default model whose record names the planner features
    path = _untrained(S1, tmp_path / "planner_record", None)
    (path.parent / "run.json").write_text(
        json.dumps(
            {
                "algo": "maskable_ppo",
                "env": S1,
                "seed": 0,
                "normalize": False,
                "env_kwargs": PLANNER,
            }
        )
    )
    with pytest.raises(ConfigError, match="with the planner features of its run record appended"):
        make_agent(f"maskable_ppo:{path}", gym.make(S1))
    # an unknown value is a ConfigError naming the field
    (path.parent / "run.json").write_text(
        json.dumps(
            {
                "algo": "maskable_ppo",
                "env": S1,
                "seed": 0,
                "env_kwargs": {"observation_features": "oracle"},
            }
        )
    )
    with pytest.raises(ConfigError, match=r"env_kwargs\.observation_features: got 'oracle'"):
        model_run_record(path)


def test_without_a_run_record_the_features_follow_the_models_space(planner_run, tmp_path):
    lone = tmp_path / "lone"
    lone.mkdir()
    shutil.copy(planner_run, lone / "m.zip")
    shutil.copy(planner_run.parent / "vecnormalize.pkl", lone / "m.vecnormalize.pkl")
    with pytest.warns(UncheckedModelWarning):
        agent = make_agent(f"maskable_ppo:{lone / 'm.zip'}", gym.make(S1))
    assert agent.observation_features == "planner"


# ------------------------------------------------------------ (c) a row of its own


def test_the_manifest_gives_the_variant_a_row_of_its_own(models):
    specs = rl_specs(models, ["maskable_ppo", "maskable_ppo_planner"], S1)
    assert list(specs) == ["maskable_ppo", "maskable_ppo_planner"]
    (plain,), (variant,) = specs["maskable_ppo"], specs["maskable_ppo_planner"]
    assert plain["label"] == "maskable_ppo[0]" and variant["label"] == "maskable_ppo_planner[1]"
    assert plain["spec"] == f"maskable_ppo:{models / 'maskable_ppo/bot_env_Scenario1-v0/0.zip'}"
    assert variant["spec"] == (
        f"maskable_ppo:{models / 'maskable_ppo_planner/bot_env_Scenario1-v0/1.zip'}"
    )
    assert variant["n_envs"] == 8 and variant["timesteps"] == STEPS
    assert variant["curve"].endswith(
        "maskable_ppo_planner/bot_env_Scenario1-v0/1.learning_curve.csv"
    )
    off = EVAL_SEED_OFFSET
    assert training_seed_ranges({S1: specs}) == [(0, 0), (off, off), (1, 8), (off + 1, off + 1)]
    env = gym.make(S1)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UncheckedModelWarning)  # both have their records
        assert make_agent(plain["spec"], env).observation_features is None
        assert make_agent(variant["spec"], env).observation_features == "planner"


@pytest.mark.parametrize(
    ("names", "words"),
    [
        (["maskable_ppo_nope"], "rl.algos: got 'maskable_ppo_nope'"),
        (["ppo"], "rl.algos: got 'ppo'; allowed: an algorithm with models"),
    ],
)
def test_unknown_names_and_names_without_models_are_refused(models, names, words):
    with pytest.raises(ConfigError, match=re.escape(words)):
        rl_specs(models, names, S1)
    with pytest.raises(ConfigError, match=re.escape("rl.algos")):
        rl_specs(models, ["maskable_ppo_planner"], S3)  # no models of scenario 3


def test_experiments_accept_variant_names(tmp_path):
    head = "envs: [bot_env/Scenario1-v0]\nagents: [mdp, oracle]\nseed: 0\nepisodes: 3\n"
    path = tmp_path / "exp.yaml"
    path.write_text(head + "rl: {models: models, algos: [maskable_ppo, maskable_ppo_planner]}\n")
    assert load_experiment(path).rl_algos == ("maskable_ppo", "maskable_ppo_planner")
    for bad in ("[maskable_ppo_nope]", "[[maskable_ppo]]"):
        path.write_text(head + f"rl: {{models: models, algos: {bad}}}\n")
        with pytest.raises(ConfigError, match=re.escape("experiment.rl.algos")):
            load_experiment(path)
