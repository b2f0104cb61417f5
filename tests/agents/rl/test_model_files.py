"""Models you can trust to load: a manifest's files must have its SHA-256, checked unpickled.

A copy of a committed model (and its manifest record) in a tmp folder, with one byte changed,
must be refused with one line before any zip, pickle or torch file is opened; an intact copy
loads. The SB3 zips name no TensorBoard folder of the training machine.
"""

from __future__ import annotations

import hashlib
import json
import pickle
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import gymnasium as gym
import pytest
from helpers import ROOT

from agents.cli import main
from agents.rl.model_files import (
    UnhashedModelWarning,
    check_model_files,
    set_tensorboard_log,
    tensorboard_log,
)
from agents.rl.model_loading import check_model
from agents.rl.run_records import read_manifest_records
from agents.rl.training_models import continued_model
from bot_env.validation import ConfigError

S1 = "bot_env/Scenario1-v0"
MODEL = "ppo/bot_env_Scenario1-v0/0.zip"


def _copy(root: Path, drop: tuple[str, ...] = (), model: str = MODEL) -> Path:
    """A committed model, its statistics and its manifest record (less ``drop``) in ``root``."""
    src = ROOT / "models" / model
    dest = root / model
    dest.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(src, dest)
    shutil.copy(src.with_name("0.vecnormalize.pkl"), dest.with_name("0.vecnormalize.pkl"))
    records = json.loads((ROOT / "models" / "manifest.json").read_text())
    rec = next(r for r in records if r["model"] == model)
    rec = {k: v for k, v in rec.items() if k not in drop}
    (root / "manifest.json").write_text(json.dumps([rec]))
    return dest


def _flip(path: Path, at: int | None = None) -> None:
    """Change one byte of ``path`` (in the middle unless ``at``)."""
    data = bytearray(path.read_bytes())
    i = len(data) // 2 if at is None else at
    data[i] ^= 0x01
    path.write_bytes(bytes(data))


@pytest.fixture
def no_unpickling(monkeypatch):
    """Every way a model or its statistics is opened, recorded (and made to fail)."""
    import cloudpickle
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    # numba's cache reads compiled kernels with pickle: load the ones a check touches first
    # (the scenario's limits), so that only the model's own files can trip the guard
    gym.make(S1)
    calls: list[str] = []

    def refuse(name):
        def opened(*args, **kwargs):
            calls.append(name)
            raise AssertionError(f"{name} called: a file was opened before its hash was checked")

        return opened

    for target, name in (
        (zipfile, "ZipFile"),
        (pickle, "load"),
        (pickle, "loads"),
        (cloudpickle, "loads"),
        (torch, "load"),
    ):
        monkeypatch.setattr(target, name, refuse(f"{target.__name__}.{name}"))
    monkeypatch.setattr(PPO, "load", refuse("PPO.load"))
    monkeypatch.setattr(VecNormalize, "load", refuse("VecNormalize.load"))
    return calls


def _one_line(err: pytest.ExceptionInfo) -> str:
    text = str(err.value)
    assert "\n" not in text, text
    return text


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("which", ["0.zip", "0.vecnormalize.pkl"])
def test_a_tampered_file_is_refused_before_anything_is_unpickled(tmp_path, no_unpickling, which):
    path = _copy(tmp_path / "models")
    tampered = path.with_name(which)
    expected = _sha(tampered)
    _flip(tampered)
    key = "model_sha256" if which == "0.zip" else "vecnormalize_sha256"
    with pytest.raises(ConfigError) as err:
        check_model("ppo", path, S1)
    text = _one_line(err)
    assert str(tampered) in text and key in text and "manifest.json" in text
    assert expected in text and _sha(tampered) in text  # expected and got
    assert "allowed:" in text and "git checkout" in text
    assert no_unpickling == []


def test_bot_eval_refuses_a_tampered_model_with_one_line(tmp_path, capsys, no_unpickling):
    path = _copy(tmp_path / "models")
    _flip(path, at=len(path.read_bytes()) - 10)  # in the zip's directory
    argv = ["eval", "--env", S1, "--agent", f"ppo:{path}", "--episodes", "1"]
    assert main([*argv, "--out", str(tmp_path / "e"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert err.startswith("bot eval: error: model: ") and "model_sha256" in err
    assert no_unpickling == [] and not (tmp_path / "e").exists()


def test_continuing_a_tampered_model_is_refused_before_it_is_loaded(tmp_path, no_unpickling):
    """``bot train -i`` and ``train_baselines.py --extend`` load through ``continued_model``."""
    path = _copy(tmp_path / "models")
    _flip(path.with_name("0.vecnormalize.pkl"))
    with pytest.raises(ConfigError, match="vecnormalize_sha256"):
        continued_model("ppo", path, None, None, {}, 0, None, 0)  # type: ignore[arg-type]
    assert no_unpickling == []


def test_an_intact_copy_loads_and_acts_as_the_committed_model(tmp_path):
    path = _copy(tmp_path / "models")
    record = check_model("ppo", path, S1)
    assert record is not None and record.seed == 0
    assert record.source == (tmp_path / "models" / "manifest.json").resolve()


def test_a_record_without_hashes_loads_with_a_warning(tmp_path):
    path = _copy(tmp_path / "models", drop=("model_sha256", "vecnormalize_sha256"))
    with pytest.warns(UnhashedModelWarning, match="model_sha256"):
        check_model_files(path, path.with_name("0.vecnormalize.pkl"))


def test_statistics_the_record_does_not_hash_are_refused(tmp_path, no_unpickling):
    path = _copy(tmp_path / "models", drop=("vecnormalize_sha256",))
    with pytest.raises(ConfigError) as err:
        check_model("ppo", path, S1)
    assert "0.vecnormalize.pkl" in _one_line(err) and "--no-normalize" in _one_line(err)
    assert no_unpickling == []


def test_a_model_no_manifest_lists_is_not_checked(tmp_path):
    path = _copy(tmp_path / "models")
    (tmp_path / "models" / "manifest.json").unlink()
    _flip(path, at=len(path.read_bytes()) // 3)
    check_model_files(path, path.with_name("0.vecnormalize.pkl"))  # no record: no hash


@pytest.mark.parametrize("value", ["abc", "A" * 64, 7, None])
def test_a_malformed_hash_in_a_manifest_is_one_line(tmp_path, value):
    path = _copy(tmp_path / "models")
    manifest = tmp_path / "models" / "manifest.json"
    (rec,) = json.loads(manifest.read_text())
    manifest.write_text(json.dumps([{**rec, "model_sha256": value}]))
    with pytest.raises(ConfigError) as err:
        check_model_files(path, None)
    assert "model_sha256" in _one_line(err) and "64 lower-case hex digits" in _one_line(err)


def test_every_committed_record_hashes_its_files():
    models = ROOT / "models"
    records = read_manifest_records(models / "manifest.json")
    assert len(records) >= 60
    for rec in records:
        path = models / rec["model"]
        assert rec["model_sha256"] == _sha(path), rec["model"]
        assert rec["vecnormalize_sha256"] == _sha(path.with_name(f"{path.stem}.vecnormalize.pkl"))


def test_set_tensorboard_log_changes_that_value_only(tmp_path):
    path = _copy(tmp_path / "models")
    set_tensorboard_log(path, "/some/where/tb")
    with zipfile.ZipFile(path) as zf:
        before = {i.filename: zf.read(i) for i in zf.infolist()}
    old = set_tensorboard_log(path, "<runs>/x/tb")
    assert old == "/some/where/tb" and tensorboard_log(path) == "<runs>/x/tb"
    with zipfile.ZipFile(path) as zf:
        after = {i.filename: zf.read(i) for i in zf.infolist()}
    assert list(after) == list(before)
    assert {k: v for k, v in after.items() if k != "data"} == {
        k: v for k, v in before.items() if k != "data"
    }
    old_data, new_data = json.loads(before["data"]), json.loads(after["data"])
    assert new_data == {**old_data, "tensorboard_log": "<runs>/x/tb"}
    assert after["data"] == before["data"].replace(b'"/some/where/tb"', b'"<runs>/x/tb"')


def _portable_models(models: Path, *flags: str) -> subprocess.CompletedProcess:
    script = ROOT / "scripts" / "portable_models.py"
    command = [sys.executable, str(script), "--models", str(models), *flags]
    return subprocess.run(command, capture_output=True, text=True)


def test_portable_models_rewrites_records_and_checks(tmp_path):
    models = tmp_path / "models"
    path = _copy(models, drop=("model_sha256", "vecnormalize_sha256"))
    runs = tmp_path / "machine" / "runs"
    set_tensorboard_log(path, f"{runs}/campaign/runs/ppo/0/tb")  # as the training machine's
    assert _portable_models(models, "--check").returncode == 1
    refused = _portable_models(models, "--runs-root", str(tmp_path / "elsewhere"))
    assert refused.returncode != 0 and "--runs-root" in refused.stderr
    done = _portable_models(models, "--runs-root", str(runs))
    assert done.returncode == 0, done.stderr
    assert tensorboard_log(path) == "<runs>/campaign/runs/ppo/0/tb"
    (rec,) = json.loads((models / "manifest.json").read_text())
    assert rec["model_sha256"] == _sha(path)
    assert rec["vecnormalize_sha256"] == _sha(path.with_name("0.vecnormalize.pkl"))
    check_model("ppo", path, S1)  # loads: the hashes are those of the rewritten file
    assert _portable_models(models, "--check").returncode == 0
    _flip(path)
    checked = _portable_models(models, "--check")
    assert checked.returncode == 1 and "model_sha256" in checked.stdout
    again = _portable_models(models, "--runs-root", str(runs))  # never re-blesses a change
    assert again.returncode != 0 and "model_sha256" in again.stderr
