"""``bot train -i``: a continued model keeps what it was trained with, or is refused (issue 25).

A committed model has no run folder: its hyperparameters come from its ``models/manifest.json``
record (the file it names, with the record's ``n_envs``, vec env, ...), never silently from
``configs/agents/ALGO.yaml``; one line says which source was used; ``--config`` wins, and says
so; a model with no record at all is refused in one line before any env is built.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import yaml
from helpers import ROOT

import bot_env  # noqa: F401
from agents.cli import main
from agents.rl.continuation import continued_entry
from bot_env.validation import ConfigError

S1 = "bot_env/Scenario1-v0"
COMMITTED = ROOT / "models" / "ppo" / "bot_env_Scenario1-v0" / "0.zip"
#: what models/manifest.json says models/ppo/bot_env_Scenario1-v0/0.zip was trained with
#: (configs/agents/converged/ppo.yaml and the record's run settings)
TRAINED = {
    "gamma": 0.9643577415812616,
    "learning_rate": 0.0009243021996033619,
    "batch_size": 1024,
    "n_steps": 256,
    "n_envs": 64,
    "vec": "native",
}
#: cheap acoustics: the same spaces and scenario name (as tests/agents/rl/test_rl_loading.py)
COARSE = (
    "fields:{'grid': {'range_step': 1000.0, 'depth_step': 50.0}, "
    "'solver': {'dr_wavelengths': 30.0, 'dz_wavelengths': 0.25}}"
)


def _one_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    return err


def test_continuing_a_committed_model_keeps_its_manifest_hyperparameters(tmp_path, capsys):
    """Today's values of configs/agents/ppo.yaml (gamma 0.99, 3e-4, batch 256, 8 dummy envs)
    were used before: a continuation must train with the model's own."""
    from stable_baselines3 import PPO

    out = tmp_path / "runs"
    argv = ["train", "--algo", "ppo", "--env", S1, "-i", str(COMMITTED), "-n", "1"]
    argv += ["--out", str(out), "--no-progress", "--verbose", "0", "--tensorboard-log", ""]
    assert main([*argv, "--env-kwargs", COARSE]) == 0  # one rollout: 64 envs x 256 steps
    said = [s for s in capsys.readouterr().out.splitlines() if s.startswith("continuing ")]
    assert len(said) == 1, said
    assert "manifest.json" in said[0] and "converged/ppo.yaml" in said[0], said[0]
    run = out / "ppo" / "bot_env_Scenario1-v0" / "0"  # the record's seed
    info = json.loads((run / "run.json").read_text())
    assert info["n_envs"] == TRAINED["n_envs"] and info["options"]["vec"] == TRAINED["vec"]
    assert info["options"]["eval_freq"] == 100_000 and info["options"]["eval_episodes"] == 50
    assert info["timesteps"] == 64 * 256
    model = PPO.load(str(run / "model.zip"), device="cpu")
    assert model.gamma == pytest.approx(TRAINED["gamma"], rel=1e-12)
    assert model.learning_rate == pytest.approx(TRAINED["learning_rate"], rel=1e-12)
    assert (model.batch_size, model.n_steps, model.n_envs) == (1024, 256, 64)
    assert model.clip_range(1.0) == pytest.approx(0.4)
    entry = yaml.safe_load((run / "config.yaml").read_text())
    assert entry[S1]["gamma"] == pytest.approx(TRAINED["gamma"], rel=1e-12)
    assert entry["bot_train"][S1]["vec"] == "native"


def test_a_model_without_any_record_is_refused_in_one_line(tmp_path, capsys, no_env):
    folder = tmp_path / "loose"
    folder.mkdir()
    shutil.copy(COMMITTED, folder / "0.zip")
    shutil.copy(COMMITTED.with_name("0.vecnormalize.pkl"), folder / "0.vecnormalize.pkl")
    out = tmp_path / "runs"
    argv = ["train", "--algo", "ppo", "--env", S1, "-i", str(folder / "0.zip"), "-n", "1"]
    assert main([*argv, "--out", str(out), "--no-progress"]) == 2
    err = _one_line(capsys)
    assert "trained-agent" in err and str(folder / "0.zip") in err and "--config" in err
    assert not out.exists()


def test_config_wins_over_the_record_and_says_so():
    entry, source, line = continued_entry(COMMITTED, "ppo", S1, ROOT / "configs/agents/ppo.yaml")
    assert entry["gamma"] == 0.99 and source.endswith("configs/agents/ppo.yaml")
    assert "--config" in line and "converged/ppo.yaml" in line  # the record it did not use
    loose = continued_entry(Path("elsewhere/0.zip"), "ppo", S1, "configs/agents/ppo.yaml")
    assert "no run record" in loose[2]


def _copied_manifest(tmp_path: Path, hyperparameters: str) -> Path:
    """The committed model in a models folder of its own, its record naming ``hyperparameters``."""
    models = tmp_path / "models"
    dest = models / "ppo" / "bot_env_Scenario1-v0"
    dest.mkdir(parents=True)
    shutil.copy(COMMITTED, dest / "0.zip")
    shutil.copy(COMMITTED.with_name("0.vecnormalize.pkl"), dest / "0.vecnormalize.pkl")
    records = json.loads((ROOT / "models" / "manifest.json").read_text())
    rec = next(r for r in records if r["model"] == "ppo/bot_env_Scenario1-v0/0.zip")
    rec["options"]["hyperparameters"] = hyperparameters
    (models / "manifest.json").write_text(json.dumps([rec]))
    return dest / "0.zip"


def test_a_hyperparameter_file_changed_since_training_is_refused(tmp_path):
    changed = yaml.safe_load((ROOT / "configs/agents/converged/ppo.yaml").read_text())
    changed[S1] = {**changed[S1], "gamma": 0.99}
    config = tmp_path / "ppo.yaml"
    config.write_text(yaml.safe_dump(changed))
    model = _copied_manifest(tmp_path, str(config))
    with pytest.raises(ConfigError) as err:
        continued_entry(model, "ppo", S1, None)
    text = str(err.value)
    assert "gamma" in text and "0.99" in text and "0.964" in text and "\n" not in text


def test_a_record_naming_a_missing_file_is_refused(tmp_path):
    model = _copied_manifest(tmp_path, "configs/agents/gone/ppo.yaml")
    with pytest.raises(ConfigError) as err:
        continued_entry(model, "ppo", S1, None)
    assert "options.hyperparameters" in str(err.value) and "--config" in str(err.value)


def test_an_older_run_folder_keeps_the_options_of_its_run_json(tmp_path):
    """A run made before config.yaml kept bot train's own options: run.json has them."""
    run = tmp_path / "run"
    run.mkdir()
    (run / "model.zip").write_bytes(b"")  # not read: no saved values to compare
    entry = {"n_timesteps": 1000, "policy": "MlpPolicy", "n_envs": 2, "normalize": True}
    (run / "config.yaml").write_text(yaml.safe_dump({S1: {**entry, "n_steps": 128}}))
    options = {"vec": "native", "eval_freq": 384, "eval_episodes": 2, "save_freq": -1}
    info = {"algo": "ppo", "env": S1, "seed": 5, "n_envs": 2, "options": options}
    (run / "run.json").write_text(json.dumps(info))
    found, source, line = continued_entry(run / "model.zip", "ppo", S1, None)
    assert (found["vec"], found["eval_freq"], found["eval_episodes"]) == ("native", 384, 2)
    assert found["n_steps"] == 128 and source == str(run / "config.yaml")
    assert "run.json" in line
