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
    config = yaml.safe_load((ppo_run / "config.yaml").read_text())
    assert config["n_envs"] == 8 and config["hyperparameters"]["n_steps"] == 256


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
    with pytest.raises(ConfigError, match="could not be loaded as a ppo model"):
        make_agent(f"ppo:{bad}", env)
    with pytest.raises(ConfigError, match="ALGO:PATH"):
        make_agent(f"sac:{bad}", env)


def test_hyperparameters_are_zoo_style(tmp_path):
    path = tmp_path / "ppo.yaml"
    path.write_text("default: {n_steps: 128, gamma: 0.9}\nbot_env/Scenario2-v0: {gamma: 0.95}\n")
    assert load_hyperparameters("ppo", "bot_env/Scenario1-v0", path)["gamma"] == 0.9
    p2 = load_hyperparameters("ppo", "bot_env/Scenario2-v0", path)
    assert p2 == {"n_steps": 128, "gamma": 0.95}
    path.write_text("default: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_hyperparameters("ppo", "bot_env/Scenario1-v0", path)
