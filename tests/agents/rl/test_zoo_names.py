"""rl-zoo3's algorithm names wherever ``bot`` takes an algorithm (issue 25).

``ppo_lstm`` is RecurrentPPO and ``ppo_mask`` MaskablePPO (sb3-contrib's names in rl-zoo3):
``bot train --algo``, ``bot eval --agent ALGO:PATH`` (and an agent mapping's ``name``), an
experiment's ``rl.algos`` and the Python API read them as ours.
"""

from __future__ import annotations

import pytest
from helpers import ROOT

from agents.cli import build_parser
from agents.experiments.experiment import load_experiment
from agents.registry import parse_agent_spec
from agents.rl.algorithms import ZOO_ALIASES, algo_class, check_algo, variant_algo
from bot_env.validation import ConfigError

ALIASES = [("ppo_lstm", "recurrent_ppo"), ("ppo_mask", "maskable_ppo")]


def test_the_aliases_are_rl_zoo3s():
    assert ZOO_ALIASES == dict(ALIASES)


@pytest.mark.parametrize(("zoo", "ours"), ALIASES)
def test_bot_train_takes_rl_zoo3s_names(zoo, ours):
    args = build_parser().parse_args(["train", "--algo", zoo, "--env", "bot_env/Scenario1-v0"])
    assert args.algo == ours  # its run folder: runs/<ours>/...


@pytest.mark.parametrize(("zoo", "ours"), ALIASES)
def test_agents_and_the_api_take_rl_zoo3s_names(zoo, ours):
    assert check_algo(zoo) == ours and variant_algo(zoo) == (ours, {})
    assert algo_class(zoo) is algo_class(ours)
    spec = parse_agent_spec(f"{zoo}:models/x/0.zip")
    assert (spec.name, spec.path, spec.is_rl) == (ours, "models/x/0.zip", True)
    mapping = parse_agent_spec({"name": zoo, "path": "models/x/0.zip"})
    assert mapping.name == ours and mapping.is_rl


def test_an_experiment_takes_rl_zoo3s_names(tmp_path):
    path = tmp_path / "exp.yaml"
    path.write_text(
        "envs: [bot_env/Scenario1-v0]\nagents: [greedy, oracle]\nreference: greedy\n"
        f"seed: 5000\nepisodes: 1\nrl: {{models: {ROOT / 'models'}, algos: [ppo_mask, ppo]}}\n"
    )
    assert load_experiment(path).rl_algos == ("maskable_ppo", "ppo")


def test_an_unknown_name_lists_both_kinds():
    with pytest.raises(ConfigError) as err:
        check_algo("ppo_gru")
    assert "ppo_gru" in str(err.value) and "ppo_lstm" in str(err.value)
