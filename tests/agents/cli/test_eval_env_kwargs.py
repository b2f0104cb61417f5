"""A run's env kwargs reach its evaluation (issue 25): never silently the scenario's own.

A model trained with ``--env-kwargs horizon_steps:20`` plays 20-step episodes in ``bot eval``
(its run record's env kwargs are applied, and said), ``bot eval --env-kwargs`` that differ are
refused in one line, and so is the model in ``bot compare``, which plays the scenario's 40
steps.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

import bot_env  # noqa: F401
from agents.cli import main
from agents.rl.train import train

S1 = "bot_env/Scenario1-v0"
#: cheap acoustics: the same spaces and scenario name (as tests/agents/rl/test_rl_loading.py)
COARSE = {
    "fields": {
        "grid": {"range_step": 1000.0, "depth_step": 50.0},
        "solver": {"dr_wavelengths": 30.0, "dz_wavelengths": 0.25},
    }
}
SHORT = {"horizon_steps": 20, **COARSE}


@pytest.fixture(scope="module")
def short_model(tmp_path_factory) -> str:
    """A tiny PPO model trained on 20-step episodes (64 steps, 1 env, no evaluations)."""
    out = tmp_path_factory.mktemp("runs")
    run = train(
        "ppo",
        S1,
        64,
        0,
        out,
        progress=False,
        env_kwargs=SHORT,
        overrides={"n_envs": 1, "eval_freq": 0},
        hyperparams={"n_steps": 64, "batch_size": 64, "policy_kwargs": "dict(net_arch=[8])"},
        tensorboard_log=None,
    )
    return f"ppo:{run / 'model.zip'}"


def _eval(tmp_path, *argv: str) -> int:
    out = ["--out", str(tmp_path / "e"), "--no-progress", "--workers", "1"]
    return main(["eval", "--env", S1, "--episodes", "1", *out, *argv])


def _one_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    return err


def test_bot_eval_plays_the_episodes_the_model_was_trained_on(tmp_path, capsys, short_model):
    assert _eval(tmp_path, "--agent", short_model) == 0
    said = [line for line in capsys.readouterr().out.splitlines() if "env kwargs" in line]
    assert len(said) == 1 and "horizon_steps:20" in said[0] and "run.json" in said[0], said
    episodes = json.loads((tmp_path / "e" / "episodes.json").read_text())
    assert [e["steps"] for e in episodes] == [20]
    settings = json.loads((tmp_path / "e" / "run.json").read_text())
    assert "horizon_steps" in json.dumps(settings)


def test_bot_eval_env_kwargs_that_differ_from_the_run_are_refused(tmp_path, capsys, short_model):
    fields = "fields:" + json.dumps(COARSE["fields"])
    code = _eval(tmp_path, "--agent", short_model, "--env-kwargs", "horizon_steps:40", fields)
    assert code == 2
    err = _one_line(capsys)
    assert "--env-kwargs" in err and "horizon_steps" in err and "20" in err and "40" in err
    assert not (tmp_path / "e").exists()


def test_bot_eval_env_kwargs_as_the_run_gave_them(tmp_path, short_model):
    fields = "fields:" + json.dumps(COARSE["fields"])
    code = _eval(tmp_path, "--agent", short_model, "--env-kwargs", "horizon_steps:20", fields)
    assert code == 0
    episodes = json.loads((tmp_path / "e" / "episodes.json").read_text())
    assert [e["steps"] for e in episodes] == [20]


def test_bot_eval_env_kwargs_reach_the_other_agents(tmp_path):
    fields = "fields:" + json.dumps(COARSE["fields"])
    code = _eval(tmp_path, "--agent", "no_control", "--env-kwargs", "horizon_steps:12", fields)
    assert code == 0
    episodes = json.loads((tmp_path / "e" / "episodes.json").read_text())
    assert [e["steps"] for e in episodes] == [12]


def test_bot_eval_bad_env_kwargs_are_one_line_before_any_work(tmp_path, capsys):
    assert _eval(tmp_path, "--agent", "no_control", "--env-kwargs", "horizon_stepz:12") == 2
    err = _one_line(capsys)
    assert "--env-kwargs" in err and "horizon_stepz" in err


def test_bot_compare_refuses_a_model_of_other_episodes(tmp_path, capsys, short_model):
    """A comparison plays each scenario as it is: its 40 steps, not the model's 20."""
    run = Path(short_model.split(":", 1)[1]).parent
    models = tmp_path / "models"
    dest = models / "ppo" / "bot_env_Scenario1-v0"
    dest.mkdir(parents=True)
    shutil.copy(run / "model.zip", dest / "0.zip")
    shutil.copy(run / "vecnormalize.pkl", dest / "0.vecnormalize.pkl")
    info = json.loads((run / "run.json").read_text())
    record = {**info, "model": "ppo/bot_env_Scenario1-v0/0.zip"}
    (models / "manifest.json").write_text(json.dumps([record]))
    config = tmp_path / "exp.yaml"
    config.write_text(
        "envs: [bot_env/Scenario1-v0]\nagents: [greedy, oracle]\nreference: greedy\n"
        f"seed: 5000\nepisodes: 1\nrl: {{models: {models}, algos: [ppo]}}\n"
    )
    argv = ["compare", "--config", str(config), "--out", str(tmp_path / "c"), "--no-progress"]
    assert main(argv) == 2
    err = _one_line(capsys)
    assert "rl.models" in err and "ppo[0]" in err
    assert "horizon_steps 20 (trained) against 40 (evaluation)" in err
    assert not (tmp_path / "c").exists()
