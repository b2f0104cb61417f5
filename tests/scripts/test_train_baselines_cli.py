"""scripts/train_baselines.py's command line: which env ids it accepts."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "train_baselines.py"


def _parse(*argv: str) -> subprocess.CompletedProcess:
    """Run the script's parser only (``--help`` after the flags: nothing is trained)."""
    return subprocess.run(
        [sys.executable, str(SCRIPT), *argv, "--help"], capture_output=True, text=True
    )


@pytest.mark.parametrize("env_id", ["bot_env/Scenario1-v0", "bot_env/Scenario5-v0"])
def test_every_registered_scenario_can_be_trained(env_id):
    assert _parse("--envs", env_id).returncode == 0


def test_an_unknown_env_id_is_refused_with_the_allowed_ones():
    done = _parse("--envs", "bot_env/Scenario9-v0")
    assert done.returncode == 2
    assert "bot_env/Scenario9-v0" in done.stderr and "bot_env/Scenario5-v0" in done.stderr


TINY_PPO = """\
bot_env/Scenario1-v0:
  policy: MlpPolicy
  n_envs: 2
  vec: native
  normalize: true
  n_steps: 32
  batch_size: 32
  n_epochs: 1
  eval_freq: 64
  eval_episodes: 2
  policy_kwargs: "dict(net_arch=[8])"
"""


def _command(tmp_path: Path, steps: int, *flags: str, seed: int = 3) -> list[str]:
    return [
        sys.executable,
        str(SCRIPT),
        "--config-dir",
        str(tmp_path / "conf"),
        "--algos",
        "ppo",
        "--envs",
        "bot_env/Scenario1-v0",
        "--seeds",
        str(seed),
        "--timesteps",
        str(steps),
        "--workers",
        "1",
        "--runs",
        str(tmp_path / "runs"),
        "--models",
        str(tmp_path / "models"),
        *flags,
    ]


def _train(tmp_path: Path, steps: int, *flags: str, conf: str = "conf") -> list[dict]:
    command = _command(tmp_path, steps, *flags)
    command[command.index("--config-dir") + 1] = str(tmp_path / conf)
    subprocess.run(command, check=True, capture_output=True, text=True)
    return json.loads((tmp_path / "models" / "manifest.json").read_text())


def test_two_campaigns_on_one_models_folder_keep_each_others_records(tmp_path):
    (tmp_path / "conf").mkdir()
    (tmp_path / "conf" / "ppo.yaml").write_text(TINY_PPO)
    procs = [
        subprocess.Popen(_command(tmp_path, 64, seed=s), stderr=subprocess.DEVNULL) for s in (5, 6)
    ]
    assert [p.wait() for p in procs] == [0, 0]
    manifest = json.loads((tmp_path / "models" / "manifest.json").read_text())
    assert sorted(r["seed"] for r in manifest) == [5, 6]


def test_extend_continues_a_run_and_joins_its_record_and_curve(tmp_path):
    from stable_baselines3 import PPO

    (tmp_path / "conf").mkdir()
    (tmp_path / "conf" / "ppo.yaml").write_text(TINY_PPO)
    (first,) = _train(tmp_path, 128)
    _check_files(tmp_path, first)
    curve = tmp_path / "models" / "ppo" / "bot_env_Scenario1-v0" / "3.learning_curve.csv"
    first_rows = curve.read_text().splitlines()
    (again,) = _train(tmp_path, 128, "--extend")  # enough steps already: nothing to do
    assert again == first
    (rec,) = _train(tmp_path, 256, "--extend")
    assert first["timesteps"] == 128 and rec["timesteps"] == 256
    assert rec["extended_from"] == first
    _check_files(tmp_path, rec)  # the continued model's hashes, checked when it was loaded
    # the records name no path of this machine: folders outside the repository by name only
    assert rec["options"]["hyperparameters"] == str(tmp_path / "conf" / "ppo.yaml")  # --extend
    portable = json.loads(json.dumps(rec))
    del (
        portable["options"]["hyperparameters"],
        portable["extended_from"]["options"]["hyperparameters"],
    )
    assert str(tmp_path) not in json.dumps(portable)
    assert "--runs <runs>/runs --models <runs>/models" in rec["command"]
    assert rec["trained_agent"] == "<runs>/models/ppo/bot_env_Scenario1-v0/3.zip"
    assert first["trained_agent"] is None
    assert rec["wall_time_s"] > first["wall_time_s"]
    model = PPO.load(tmp_path / "models" / rec["model"], device="cpu")
    assert model.num_timesteps == 256  # the continued model, not a new one
    rows = curve.read_text().splitlines()
    assert rows[: len(first_rows)] == first_rows and rows.count(rows[0]) == 1
    steps = [int(r.split(",")[0]) for r in rows[1:]]
    assert steps == sorted(steps) and steps[-1] == 256 and len(steps) > len(first_rows) - 1
    # other hyperparameters than the first part's: refused before anything trains
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "ppo.yaml").write_text(TINY_PPO.replace("n_steps: 32", "n_steps: 64"))
    with pytest.raises(subprocess.CalledProcessError) as err:
        _train(tmp_path, 384, "--extend", conf="other")
    assert "extend: ppo bot_env/Scenario1-v0 seed 3: --config-dir gives" in err.value.stderr
    assert not list((tmp_path / "runs" / "ppo" / "bot_env_Scenario1-v0").glob("3_3"))
    (tmp_path / "more").mkdir()  # more evaluation episodes: the same training, allowed
    (tmp_path / "more" / "ppo.yaml").write_text(
        TINY_PPO.replace("eval_episodes: 2", "eval_episodes: 3")
    )
    (twice,) = _train(tmp_path, 384, "--extend", conf="more")  # it keeps the chain
    assert twice["timesteps"] == 384 and twice["extended_from"] == rec
    assert twice["extended_from"]["extended_from"] == first


def _check_files(tmp_path: Path, rec: dict) -> None:
    """The record hashes its files; the zip names no folder of this machine (tmp_path)."""
    import hashlib
    import zipfile

    model = tmp_path / "models" / rec["model"]
    stats = model.with_name(f"{model.stem}.vecnormalize.pkl")
    assert rec["model_sha256"] == hashlib.sha256(model.read_bytes()).hexdigest()
    assert rec["vecnormalize_sha256"] == hashlib.sha256(stats.read_bytes()).hexdigest()
    with zipfile.ZipFile(model) as zf:
        data = zf.read("data").decode()
    assert str(tmp_path) not in data
    tb = json.loads(data)["tensorboard_log"]
    assert tb is None or tb.startswith("<runs>/runs/ppo/bot_env_Scenario1-v0/3"), tb


def _script():
    spec = importlib.util.spec_from_file_location("train_baselines", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_recorded_commands_name_paths_from_the_repository_root(tmp_path):
    script = _script()
    root = SCRIPT.parents[1]
    words = ["scripts/train_baselines.py", "--config-dir", "configs/agents/converged"]
    words += ["--runs", str(tmp_path / "campaign" / "runs"), f"--models={root / 'models'}"]
    words += ["--envs", "bot_env/Scenario1-v0"]
    assert script.portable_command(words) == (
        "scripts/train_baselines.py --config-dir configs/agents/converged --runs <runs>/runs "
        "--models=models --envs bot_env/Scenario1-v0"
    )
    assert script.portable_path(root / "models" / "ppo" / "x.zip") == "models/ppo/x.zip"
    assert script.portable_path(root) == "."
    runs = tmp_path / "campaign" / "runs"
    assert script.portable_tensorboard(f"{runs}/ppo/x/0/tb", runs) == "<runs>/runs/ppo/x/0/tb"
    assert script.portable_tensorboard(f"{root}/runs/ppo/tb", runs) == "runs/ppo/tb"
    assert script.portable_tensorboard(None, runs) is None
