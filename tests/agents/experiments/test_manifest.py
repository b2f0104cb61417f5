"""``models/manifest.json``: its records are checked, its paths stay inside, its seeds are known."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from helpers import ROOT

from agents.experiments.manifest import (
    rl_specs,
    seed_overlaps,
    seed_ranges,
    training_seed_ranges,
)
from agents.rl.hyperparameters import EVAL_SEED_OFFSET
from agents.rl.run_records import model_run_record
from bot_env.validation import ConfigError

S1 = "bot_env/Scenario1-v0"


def _record(**changes) -> dict:
    rec = {
        "algo": "ppo",
        "env": S1,
        "seed": 0,
        "timesteps": 100,
        "wall_time_s": 1.0,
        "model": "ppo/bot_env_Scenario1-v0/0.zip",
    }
    rec.update(changes)
    return {k: v for k, v in rec.items() if v is not None}


def _models(tmp_path: Path, *records: dict) -> Path:
    (tmp_path / "manifest.json").write_text(json.dumps(list(records)))
    return tmp_path


@pytest.mark.parametrize("key", ["seed", "algo", "env", "model", "timesteps", "wall_time_s"])
def test_a_record_without_a_required_key_is_a_clear_error(tmp_path, key):
    models = _models(tmp_path, _record(**{key: None}))
    with pytest.raises(ConfigError) as err:
        rl_specs(models, ["ppo"], S1)
    text = str(err.value)
    assert "\n" not in text and repr(key) in text and "manifest.json" in text


@pytest.mark.parametrize(
    ("changes", "field"),
    [({"seed": "0"}, "seed"), ({"seed": -1}, "seed"), ({"timesteps": 1.5}, "timesteps")],
)
def test_a_record_of_the_wrong_type_is_a_clear_error(tmp_path, changes, field):
    with pytest.raises(ConfigError, match=re.escape(f".{field}: got")):
        rl_specs(_models(tmp_path, _record(**changes)), ["ppo"], S1)


def test_a_manifest_that_is_not_a_list_of_records(tmp_path):
    with pytest.raises(ConfigError, match="record 0"):
        rl_specs(_models(tmp_path, "ppo"), ["ppo"], S1)


@pytest.mark.parametrize(
    "model", ["/etc/passwd.zip", "../elsewhere/0.zip", "ppo/../../../outside.zip"]
)
def test_model_paths_must_stay_inside_the_models_folder(tmp_path, model):
    folder = tmp_path / "models"
    folder.mkdir()
    models = _models(folder, _record(model=model))
    with pytest.raises(ConfigError) as err:
        rl_specs(models, ["ppo"], S1)
    text = str(err.value)
    assert model in text and "inside" in text and "pickles" in text


def test_a_symlink_out_of_the_models_folder_is_refused(tmp_path):
    folder = tmp_path / "models"
    (folder / "ppo").mkdir(parents=True)
    (folder / "ppo" / "link").symlink_to(tmp_path)  # a folder link that leaves models/
    models = _models(folder, _record(model="ppo/link/0.zip"))
    with pytest.raises(ConfigError, match="inside"):
        rl_specs(models, ["ppo"], S1)


def test_seed_ranges_of_a_run():
    assert seed_ranges(3, 8) == [(3, 10), (EVAL_SEED_OFFSET + 3, EVAL_SEED_OFFSET + 3)]
    ranges = seed_ranges(0, 8) + seed_ranges(1, 8)
    assert seed_overlaps(ranges, 5000, 5099) == []
    assert seed_overlaps(ranges, 8, 20) == [(1, 8)]
    assert seed_overlaps(ranges, EVAL_SEED_OFFSET, EVAL_SEED_OFFSET) == [
        (EVAL_SEED_OFFSET, EVAL_SEED_OFFSET)
    ]


def test_training_seed_ranges_use_the_shared_helper():
    info = {S1: rl_specs(ROOT / "models", ["ppo"], S1)}
    ranges = training_seed_ranges(info)
    assert sorted(ranges) == sorted(r for s in (0, 1, 2) for r in seed_ranges(s, 64))


def test_run_record_of_a_committed_model():
    rec = model_run_record(ROOT / "models" / "dqn" / "bot_env_Scenario3-v0" / "2.zip")
    assert rec is not None
    assert (rec.algo, rec.env, rec.seed, rec.n_envs) == ("dqn", "bot_env/Scenario3-v0", 2, 64)
    assert rec.source == (ROOT / "models" / "manifest.json").resolve()
    assert model_run_record(ROOT / "README.md") is None
