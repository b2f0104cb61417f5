"""RL baselines: a short training run through the CLI, loading, evaluation, reproducibility."""

import json

import gymnasium as gym
import numpy as np
import pytest
import yaml

import bot_env  # noqa: F401
from agents.cli import main
from agents.experiments.evaluation import run_episode
from agents.registry import make_agent
from agents.rl.hyperparameters import load_hyperparameters
from agents.rl.model_loading import UncheckedModelWarning
from bot_env.validation import ConfigError

STEPS = 2048


def train_via_cli(out):
    """``bot train`` of a short MaskablePPO run (seed 3) into ``out``; returns the run folder."""
    code = main(
        [
            "train",
            "--algo",
            "maskable_ppo",
            "--env",
            "bot_env/Scenario1-v0",
            "--timesteps",
            str(STEPS),
            "--seed",
            "3",
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    assert code == 0
    return out / "maskable_ppo" / "bot_env_Scenario1-v0" / "3"


@pytest.fixture(scope="module")
def ppo_run(tmp_path_factory):
    return train_via_cli(tmp_path_factory.mktemp("runs"))


def test_training_run_writes_everything(ppo_run):
    for name in ("model.zip", "vecnormalize.pkl", "config.yaml", "run.json", "learning_curve.csv"):
        assert (ppo_run / name).exists(), name
    run = json.loads((ppo_run / "run.json").read_text())
    assert run["timesteps"] == STEPS and run["seed"] == 3 and run["wall_time_s"] > 0
    assert run["versions"]["stable-baselines3"] != "not installed"
    entry = yaml.safe_load((ppo_run / "config.yaml").read_text())["bot_env/Scenario1-v0"]
    assert entry["n_envs"] == 8 and entry["n_steps"] == 256 and entry["n_timesteps"] == STEPS
    assert run["n_envs"] == 8 and run["normalize"] is True and run["finished"] is True


def test_trained_policy_plugs_into_evaluation(ppo_run):
    env = gym.make("bot_env/Scenario1-v0")
    agent = make_agent(f"maskable_ppo:{ppo_run / 'model.zip'}", env, 0)
    result = run_episode(env, agent, seed=0)
    assert result.steps == 40 and np.isfinite(result.mean_cost)


def test_training_is_reproducible_with_a_seed(ppo_run, tmp_path):
    again = train_via_cli(tmp_path) / "model.zip"
    env = gym.make("bot_env/Scenario1-v0")
    a = make_agent(f"maskable_ppo:{ppo_run / 'model.zip'}", env, 0)
    b = make_agent(f"maskable_ppo:{again}", env, 0)
    pa = [p.detach().numpy() for p in a.model.policy.parameters()]
    pb = [p.detach().numpy() for p in b.model.policy.parameters()]
    assert all(np.array_equal(x, y) for x, y in zip(pa, pb, strict=True))


def test_missing_or_corrupt_model_is_a_clear_error(tmp_path):
    env = gym.make("bot_env/Scenario1-v0")
    with pytest.raises(ConfigError, match=r"model.*existing"):
        make_agent(f"ppo:{tmp_path / 'nothing.zip'}", env)
    bad = tmp_path / "model.zip"
    bad.write_bytes(b"this is not a zip file")
    with (
        pytest.warns(UncheckedModelWarning, match="no run record"),  # and it says so first
        pytest.raises(ConfigError, match="could not be loaded as a ppo model"),
    ):
        make_agent(f"ppo:{bad}", env)
    with pytest.raises(ConfigError, match="ALGO:PATH"):
        make_agent(f"sac:{bad}", env)


def test_hyperparameters_are_read_as_rl_zoo3_reads_them(tmp_path):
    """The env id's entry, else ``default``; entries do not merge (a YAML merge key does)."""
    path = tmp_path / "ppo.yaml"
    path.write_text(
        "default: &base {n_steps: 128, gamma: 0.9}\n"
        "bot_env/Scenario2-v0: {gamma: 0.95}\n"
        "bot_env/Scenario3-v0: {<<: *base, gamma: 0.97}\n"
    )
    assert load_hyperparameters("ppo", "bot_env/Scenario1-v0", path) == {
        "n_steps": 128,
        "gamma": 0.9,
    }
    assert load_hyperparameters("ppo", "bot_env/Scenario2-v0", path) == {"gamma": 0.95}
    p3 = load_hyperparameters("ppo", "bot_env/Scenario3-v0", path)
    assert p3 == {"n_steps": 128, "gamma": 0.97}
    p3["gamma"] = 0.5  # a copy: the anchor's mapping is not changed for the next reader
    assert load_hyperparameters("ppo", "bot_env/Scenario1-v0", path)["gamma"] == 0.9
    path.write_text("default: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_hyperparameters("ppo", "bot_env/Scenario1-v0", path)


def test_a_file_without_the_env_entry_is_an_error_not_sb3_defaults(tmp_path):
    path = tmp_path / "ppo.yaml"
    path.write_text("bot_env/Scenario2-v0: {gamma: 0.95}\n")
    with pytest.raises(ConfigError) as err:
        load_hyperparameters("ppo", "bot_env/Scenario1-v0", path)
    text = str(err.value)
    assert "\n" not in text and "bot_env/Scenario1-v0" in text and "bot_env/Scenario2-v0" in text


def test_the_config_yaml_of_an_earlier_run_still_reads(tmp_path):
    """``config.yaml`` of ``bot train`` before the rl-zoo3 format: its hyperparameters."""
    path = tmp_path / "config.yaml"
    old = {
        "algo": "ppo",
        "env": "bot_env/Scenario1-v0",
        "policy": "MlpPolicy",
        "n_envs": 4,
        "normalize": True,
        "eval_freq": 5000,
        "eval_episodes": 5,
        "vec": "native",
        "hyperparameters": {"n_steps": 64, "policy_kwargs": {"net_arch": [8]}},
    }
    path.write_text(yaml.safe_dump(old))
    entry = load_hyperparameters("ppo", "bot_env/Scenario1-v0", path)
    assert entry == {
        "n_envs": 4,
        "normalize": True,
        "policy": "MlpPolicy",
        "eval_freq": 5000,
        "eval_episodes": 5,
        "vec": "native",
        "n_steps": 64,
        "policy_kwargs": {"net_arch": [8]},
    }
    with pytest.raises(ConfigError, match="Scenario2"):
        load_hyperparameters("ppo", "bot_env/Scenario2-v0", path)


@pytest.mark.parametrize("algo", ["ppo", "maskable_ppo"])
def test_every_evaluation_replays_the_same_held_out_episodes(tmp_path, algo):
    """A policy that does not learn (learning rate 0, no normalization) scores the same at
    every evaluation point: the points are paired, not new episodes each time."""
    from agents.rl.train import train

    run = train(
        algo,
        "bot_env/Scenario3-v0",
        256,
        0,
        tmp_path,
        overrides={
            "learning_rate": 0.0,
            "normalize": False,
            "n_envs": 2,
            "n_steps": 32,
            "batch_size": 32,
            "n_epochs": 1,
            "eval_freq": 64,
            "eval_episodes": 2,
            "policy_kwargs": "dict(net_arch=[8])",
        },
        progress=False,
        tensorboard_log=False,
    )
    costs = np.loadtxt(run / "learning_curve.csv", delimiter=",", skiprows=1)[:, 3]
    assert costs.size == 4 and np.all(costs == costs[0])
    episodes = np.load(run / "evaluations.npz")["results"]
    assert (episodes[1:] == episodes[0]).all() and episodes[0, 0] != episodes[0, 1]
