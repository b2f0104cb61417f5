"""rl-zoo3's formats both ways: our files as rl-zoo3 reads them, rl-zoo3's files and runs here.

:func:`zoo_reads` reproduces what rl-zoo3 does with a hyperparameter file (test_zoo_train.py
trains each shipped file in rl-zoo3 itself),
from ``rl_zoo3/exp_manager.py`` of DLR-RM/rl-baselines3-zoo at commit 22e3ff2 (2026-04-23):

* ``read_hyperparameters`` (lines 332-382): ``yaml.safe_load``, then the env id's entry, else
  ``default``;
* ``_preprocess_schedules`` (401-417): a string ``lin_<x>`` is a linear schedule from x;
* ``_preprocess_normalization`` (419-441): ``normalize`` true/false, or a string ``eval``-ed
  into VecNormalize options;
* ``_preprocess_hyperparams`` (443-525): ``n_envs`` (default 1), ``int(n_timesteps)``,
  ``policy_kwargs`` ``eval``-ed (478-480) in the module's globals, where ``th`` is torch
  (line 17) and ``nn`` is ``torch.nn`` (line 48); ``n_envs`` and ``n_timesteps`` deleted;
* ``setup_experiment`` (235-242): ``ALGOS[algo](env=env, tensorboard_log=..., seed=...,
  verbose=..., device=..., **hyperparams)``, ``policy`` among them.
"""

from __future__ import annotations

import collections
import dataclasses
import inspect
import json
import shutil
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
import yaml
from helpers import ROOT

import bot_env  # noqa: F401
from agents.registry import make_agent
from agents.rl.algorithms import ALGOS, algo_class
from agents.rl.hyperparameters import (
    algorithm_arguments,
    check_hyperparameters,
    hyperparameter_file,
    load_hyperparameters,
    policy_kwargs,
    split_run_settings,
    zoo_entry,
)
from agents.rl.model_loading import StaleStatisticsWarning, check_model, stats_paths
from agents.rl.zoo import (
    ZOO_ALGOS,
    load_zoo_yaml,
    parse_expression,
    parse_pairs,
    render_expression,
)
from bot_env.registration import SCENARIO_IDS
from bot_env.validation import ConfigError

S1 = "bot_env/Scenario1-v0"
ZOO_NAME = S1.replace("/", "-")  # rl-zoo3's folder name of the env id
COARSE = {  # cheap acoustics: the same spaces and scenario name (as test_rl_loading.py)
    "fields": {
        "grid": {"range_step": 1000.0, "depth_step": 50.0},
        "solver": {"dr_wavelengths": 30.0, "dz_wavelengths": 0.25},
    }
}


def zoo_eval(text: str):
    """rl-zoo3's ``eval`` of a string of its YAML, with the names its module has in scope."""
    return eval(text, {"nn": torch.nn, "th": torch})


def zoo_reads(path: Path, env_id: str) -> dict:
    """What rl-zoo3 does with a hyperparameter file (see the module docstring).

    Returns ``n_envs``, ``n_timesteps``, ``normalize`` (bool), ``normalize_kwargs``,
    ``env_kwargs`` and ``hyperparams`` (what it passes to the algorithm's constructor).
    """
    with open(path) as f:
        hyperparams_dict = yaml.safe_load(f)
    if env_id in hyperparams_dict:
        hyperparams = dict(hyperparams_dict[env_id])
    else:
        hyperparams = dict(hyperparams_dict["default"])
    for key in ["learning_rate", "clip_range", "clip_range_vf", "delta_std"]:
        if isinstance(hyperparams.get(key), str):
            _, initial = hyperparams[key].split("_")
            hyperparams[key] = ("linear", float(initial))
    n_envs = hyperparams.get("n_envs", 1)
    n_timesteps = int(hyperparams["n_timesteps"])
    normalize, normalize_kwargs = False, {}
    if "normalize" in hyperparams:
        normalize = hyperparams["normalize"]
        if isinstance(normalize, str):
            normalize_kwargs, normalize = zoo_eval(normalize), True
        del hyperparams["normalize"]
    for key in ("policy_kwargs", "replay_buffer_class", "replay_buffer_kwargs"):
        if isinstance(hyperparams.get(key), str):
            hyperparams[key] = zoo_eval(hyperparams[key])
    env_kwargs = hyperparams.pop("env_kwargs", {})
    hyperparams.pop("n_envs", None)
    del hyperparams["n_timesteps"]
    return {
        "n_envs": n_envs,
        "n_timesteps": n_timesteps,
        "normalize": normalize,
        "normalize_kwargs": normalize_kwargs,
        "env_kwargs": env_kwargs,
        "hyperparams": hyperparams,
    }


def zoo_binds(algo: str, hyperparams: dict) -> None:
    """rl-zoo3's constructor call binds: every key is an argument of the algorithm."""
    args = {
        k: (0.1 if isinstance(v, tuple) and v[:1] == ("linear",) else v)
        for k, v in hyperparams.items()
    }
    inspect.signature(algo_class(algo)).bind(
        env=None, tensorboard_log=None, seed=0, verbose=1, device="auto", **args
    )


# ---------------------------------------------------------------------------- expressions
@pytest.mark.parametrize(
    "text",
    [
        "dict(net_arch=[64, 64], activation_fn=nn.Tanh)",
        "dict(log_std_init=-2, ortho_init=False, activation_fn=nn.ReLU, "
        "net_arch=dict(pi=[256, 256], vf=[256, 256]))",
        "dict(lstm_hidden_size=64, net_arch=[64], enable_critic_lstm=False,)",
        "{'norm_obs': True, 'norm_reward': False}",
        "dict(optimizer_class=th.optim.Adam, optimizer_kwargs=dict(eps=1e-05))",
        "dict(activation_fn=th.nn.ELU, net_arch=[dict(pi=[8], vf=[8])])",
        "(4, 'step')",
        "-0.5",
        "None",
    ],
)
def test_zoo_expressions_parse_to_what_rl_zoo3_evaluates(text):
    value = parse_expression(text, "policy_kwargs")
    assert value == zoo_eval(text)
    assert zoo_eval(render_expression(value)) == value  # and are written back the same


@pytest.mark.parametrize(
    "text",
    [
        "__import__('os').system('echo no')",
        "os.system('echo no')",
        "dict(net_arch=open('/etc/passwd').read())",
        "(lambda: 1)()",
        "nn.functional.relu",  # a function, not a class
        "nn.Tanh()",
        "np.float64",
        "dict(**x)",
        "[1, 2",
    ],
)
def test_code_in_a_zoo_string_is_refused_never_run(text):
    with pytest.raises(ConfigError) as err:
        parse_expression(text, "policy_kwargs")
    assert "\n" not in str(err.value) and "policy_kwargs" in str(err.value)


def test_key_value_pairs_as_rl_zoo3_takes_them():
    pairs = parse_pairs(
        [
            "n_steps:128",
            "learning_rate:3e-4",
            "normalize:False",
            "use_sde:true",
            "policy_kwargs:dict(net_arch=[32])",
            "clip_range:lin_0.2",
            "tma:{'kernel': 'numba'}",
            "net:[64, 64]",
        ],
        "--hyperparams",
    )
    assert pairs == {
        "n_steps": 128,
        "learning_rate": 3e-4,
        "normalize": False,
        "use_sde": True,
        "policy_kwargs": "dict(net_arch=[32])",
        "clip_range": "lin_0.2",
        "tma": {"kernel": "numba"},
        "net": [64, 64],
    }
    for bad in (["n_steps=128"], ["n_steps:"], [":3"], ["a:1", "a:2"]):
        with pytest.raises(ConfigError, match="--hyperparams"):
            parse_pairs(bad, "--hyperparams")


# ---------------------------------------------------------------------------- our files -> rl-zoo3
@pytest.mark.parametrize("algo", ALGOS)
@pytest.mark.parametrize("env_id", sorted(SCENARIO_IDS))
def test_the_shipped_files_read_the_same_in_rl_zoo3(algo, env_id):
    """Every shipped entry: rl-zoo3 reads the run settings and arguments we train with.

    (rl-zoo3 has no MaskablePPO; its file is checked against sb3-contrib's class.)
    """
    path = hyperparameter_file(algo)
    zoo = zoo_reads(path, env_id)
    settings, params = split_run_settings(algo, load_hyperparameters(algo, env_id))
    assert (zoo["n_envs"], zoo["normalize"], zoo["n_timesteps"]) == (
        settings.n_envs,
        settings.normalize,
        settings.n_timesteps,
    )
    assert zoo["hyperparams"].pop("policy") == settings.policy
    assert zoo["hyperparams"].pop("policy_kwargs") == policy_kwargs(params.pop("policy_kwargs"))
    assert zoo["hyperparams"] == params
    zoo_binds(algo, {**zoo["hyperparams"], "policy": settings.policy})


def test_a_run_config_reads_the_same_in_rl_zoo3(tmp_path):
    """The ``config.yaml`` a run writes (:func:`zoo_entry`): rl-zoo3's reading is ours."""
    entry = {
        "n_envs": 4,
        "normalize": "dict(norm_obs=True, norm_reward=False)",
        "env_kwargs": {"horizon_steps": 20},
        "learning_rate": "lin_0.001",
        "n_steps": 64,
        "policy_kwargs": {"net_arch": [32, 32], "activation_fn": "relu"},
    }
    settings, params = split_run_settings("ppo", entry)
    path = tmp_path / "config.yaml"
    written = zoo_entry(settings, params, 5000, entry["normalize"])
    path.write_text(yaml.safe_dump({S1: written}, sort_keys=False))
    zoo = zoo_reads(path, S1)
    assert zoo["n_envs"] == 4 and zoo["n_timesteps"] == 5000
    assert zoo["normalize"] is True and zoo["normalize_kwargs"] == {
        "norm_obs": True,
        "norm_reward": False,
    }
    assert zoo["env_kwargs"] == {"horizon_steps": 20}
    assert zoo["hyperparams"]["learning_rate"] == ("linear", 0.001)
    assert zoo["hyperparams"]["policy_kwargs"] == {
        "net_arch": [32, 32],
        "activation_fn": torch.nn.ReLU,
    }
    zoo_binds("ppo", zoo["hyperparams"])
    # and back: bot train reads the same settings and arguments from it
    again, params_again = split_run_settings("ppo", load_hyperparameters("ppo", S1, path))
    assert again == dataclasses.replace(settings, n_timesteps=5000)
    assert again.normalize_kwargs == {"norm_obs": True, "norm_reward": False}
    assert policy_kwargs(params_again.pop("policy_kwargs")) == policy_kwargs(
        params.pop("policy_kwargs")
    )
    assert params_again == params


# ---------------------------------------------------------------------------- rl-zoo3 -> bot train
ZOO_FILE = """\
# in the style of rl-zoo3's hyperparams/ppo.yml
default:
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'

atari:
  policy: 'CnnPolicy'
  n_envs: 8

bot_env/Scenario1-v0:
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  n_envs: 4
  n_timesteps: !!float 2e4
  policy: 'MlpPolicy'
  n_steps: 32
  batch_size: 64
  gae_lambda: 0.8
  gamma: 0.98
  n_epochs: 20
  ent_coef: 0.0
  learning_rate: lin_0.001
  clip_range: lin_0.2
  policy_kwargs: "dict(log_std_init=-2,
                       ortho_init=False,
                       activation_fn=nn.ReLU,
                       net_arch=dict(pi=[64], vf=[64])
                       )"
"""


def test_an_rl_zoo3_file_reads_as_rl_zoo3_reads_it(tmp_path):
    path = tmp_path / "ppo.yml"
    path.write_text(ZOO_FILE)
    zoo = zoo_reads(path, S1)
    settings, params = split_run_settings("ppo", load_hyperparameters("ppo", S1, path))
    check_hyperparameters("ppo", settings, params, path)
    assert (settings.n_envs, settings.n_timesteps, settings.normalize) == (4, 20000, True)
    assert settings.normalize_kwargs == zoo["normalize_kwargs"]
    assert policy_kwargs(params["policy_kwargs"]) == zoo["hyperparams"]["policy_kwargs"]
    sb3 = algorithm_arguments(params)
    assert sb3["learning_rate"](0.25) == pytest.approx(0.25 * 0.001)  # rl-zoo3's lin_
    assert sb3["clip_range"](1.0) == pytest.approx(0.2)
    # an env id without an entry: rl-zoo3's `default`
    other = load_hyperparameters("ppo", "bot_env/Scenario2-v0", path)
    assert other == {"n_timesteps": 1e6, "policy": "MlpPolicy"}


def test_rl_zoo3_keys_bot_train_does_not_support_are_one_line_errors():
    for key, value in (("env_wrapper", ["gymnasium.wrappers.TimeLimit"]), ("frame_stack", 4)):
        with pytest.raises(ConfigError) as err:
            split_run_settings("ppo", {key: value})
        assert key in str(err.value) and "\n" not in str(err.value)


# ---------------------------------------------------------------------------- rl-zoo3's runs
def zoo_run(root: Path, algo: str = "ppo", seed: int = 0, best: bool = False) -> Path:
    """A committed model laid out as rl-zoo3 saves a run (``<algo>/<env>_1/``), with the
    ``args.yml`` and ``config.yml`` it dumps (OrderedDicts, ``_save_config``)."""
    name = ZOO_NAME
    run = root / ZOO_ALGOS.get(algo, algo) / f"{name}_1"
    (run / name).mkdir(parents=True)
    src = ROOT / "models" / "ppo" / "bot_env_Scenario1-v0" / "0.zip"
    model = run / ("best_model.zip" if best else f"{name}.zip")
    shutil.copy(src, model)
    shutil.copy(src.with_name("0.vecnormalize.pkl"), run / name / "vecnormalize.pkl")
    args = collections.OrderedDict(
        sorted(
            {"algo": ZOO_ALGOS.get(algo, algo), "env": S1, "seed": seed, "n_timesteps": -1}.items()
        )
    )
    config = collections.OrderedDict(
        sorted(
            {"n_envs": 8, "n_timesteps": 300000.0, "normalize": True, "policy": "MlpPolicy"}.items()
        )
    )
    (run / name / "args.yml").write_text(yaml.dump(args))
    (run / name / "config.yml").write_text(yaml.dump(config))
    return model


def test_zoo_yaml_dumps_read_without_constructing_objects(tmp_path):
    path = tmp_path / "args.yml"
    path.write_text(yaml.dump(collections.OrderedDict([("algo", "ppo"), ("seed", 3)])))
    assert load_zoo_yaml(path) == {"algo": "ppo", "seed": 3}
    path.write_text("a: !!python/object/apply:os.system ['echo run > /dev/null']\nb: 1\n")
    assert load_zoo_yaml(path) == {"a": None, "b": 1}


def test_an_rl_zoo3_run_loads_with_its_statistics_and_record(tmp_path):
    env = gym.make(S1, **COARSE)
    model = zoo_run(tmp_path)
    agent = make_agent(f"ppo:{model}", env)
    assert agent.normalizer is not None
    rec = agent.run_record
    assert (rec.algo, rec.env, rec.seed, rec.n_envs, rec.normalize) == ("ppo", S1, 0, 8, True)
    assert rec.source.name == "args.yml"
    assert check_model("ppo", model, S1).seed == 0  # bot eval's check, no env built
    with pytest.raises(ConfigError, match="trained with ppo"):
        make_agent(f"dqn:{model}", env)


def test_a_best_model_without_its_own_statistics_warns(tmp_path):
    """rl-zoo3's best_model.zip (and an earlier bot train run's): the final statistics."""
    env = gym.make(S1, **COARSE)
    model = zoo_run(tmp_path, best=True)
    with pytest.warns(StaleStatisticsWarning, match="final statistics"):
        agent = make_agent(f"ppo:{model}", env)
    assert agent.normalizer is not None
    run = tmp_path / "old_run"
    run.mkdir()
    shutil.copy(model, run / "best_model.zip")
    shutil.copy(model.parent / ZOO_NAME / "vecnormalize.pkl", run / "vecnormalize.pkl")
    (run / "run.json").write_text(json.dumps({"algo": "ppo", "env": S1, "seed": 0}))
    with pytest.warns(StaleStatisticsWarning):
        make_agent(f"ppo:{run / 'best_model.zip'}", env)
    shutil.copy(run / "vecnormalize.pkl", run / "best_model.vecnormalize.pkl")
    with warnings.catch_warnings():
        warnings.simplefilter("error", StaleStatisticsWarning)
        make_agent(f"ppo:{run / 'best_model.zip'}", env)  # its own: no warning


def test_each_model_file_has_its_own_statistics_file():
    names = lambda p: [q.name for q in stats_paths(Path(p))]  # noqa: E731
    assert names("r/best_model.zip") == ["best_model.vecnormalize.pkl"]
    assert names("r/rl_model_4096_steps.zip") == [
        "rl_model_4096_steps.vecnormalize.pkl",
        "rl_model_vecnormalize_4096_steps.pkl",  # SB3's CheckpointCallback
    ]
    assert names("m/3.zip") == ["3.vecnormalize.pkl", "vecnormalize.pkl", "vecnormalize.pkl"]
    assert stats_paths(Path("z/bot_env-Scenario1-v0.zip"))[-1] == Path(
        "z/bot_env-Scenario1-v0/vecnormalize.pkl"
    )
    assert np.all([isinstance(q, Path) for q in stats_paths(Path("x.zip"))])
