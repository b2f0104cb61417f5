"""Agents by name and options: one registry for the CLI, experiment files and scripts."""

from __future__ import annotations

import gymnasium as gym
import pytest
from helpers import episode_cost

import bot_env  # noqa: F401
from agents.planning.planner import QuantizedMDPPlanner
from agents.registry import agent_names, make_agent, parse_agent_spec
from bot_env.validation import ConfigError


def test_names_presets_and_options():
    env = gym.make("bot_env/Scenario3-v0", horizon_steps=4)
    agent = make_agent({"name": "mdp", "mode": "paper", "horizon": 10}, env, seed=1)
    assert isinstance(agent, QuantizedMDPPlanner)
    assert agent.config.mode == "paper" and agent.config.horizon == 10
    assert agent.name == "mdp(horizon=10,mode=paper)"
    preset = make_agent("mdp_paper", env)
    assert preset.config.mode == "paper" and preset.name == "mdp_paper"
    labelled = make_agent({"name": "greedy", "n_samples": 32, "label": "g32"}, env)
    assert labelled.name == "g32" and labelled.n_samples == 32
    assert {"mdp", "mdp_paper", "oracle", "greedy"} <= set(agent_names())


def test_a_preset_equals_its_options():
    env = gym.make("bot_env/Scenario1-v0", horizon_steps=6)
    small = {"quantizer": {"n_points": 30, "n_runs": 2000}}
    a = episode_cost(env, make_agent({"name": "mdp_paper", **small}, env, 3), 3)
    b = episode_cost(env, make_agent({"name": "mdp", "mode": "paper", **small}, env, 3), 3)
    assert a == b


@pytest.mark.parametrize(
    ("spec", "words"),
    [
        ("genius", ["agent", "genius", "mdp"]),
        ({"name": "mdp", "horizn": 5}, ["agent.mdp", "horizn", "horizon"]),
        ({"name": "random", "n_samples": 5}, ["agent.random", "no options"]),
        ({"name": "mdp", "mode": "fast"}, ["mdp.mode", "fast"]),
        ({"horizon": 5}, ["agent.name", "None"]),
        ("ppo:", ["ALGO:PATH"]),
        ("sac:model.zip", ["ALGO:PATH", "ppo"]),
        ({"name": "ppo"}, ["agent.ppo", "path"]),
        (3, ["agent", "3"]),
    ],
)
def test_bad_specs_name_the_field(spec, words):
    env = gym.make("bot_env/Scenario1-v0")
    with pytest.raises(ConfigError) as err:
        make_agent(spec, env)
    for w in words:
        assert w in str(err.value), (w, str(err.value))


def test_labels():
    assert parse_agent_spec("mdp").label == "mdp"
    assert parse_agent_spec({"name": "mdp"}).label == "mdp"
    assert parse_agent_spec({"name": "mdp_paper", "horizon": 3}).label == (
        "mdp(horizon=3,mode=paper)"
    )
    assert parse_agent_spec("ppo:a/b.zip").label == "ppo:a/b.zip"
