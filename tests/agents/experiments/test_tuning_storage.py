"""A tuning study in a database URL (``--storage``), shared by processes; the recorded command.

Workers on several machines share a study through one database (docs/cluster.md); here two
processes of this machine add trials to one study in an SQLite file given as a URL.
"""

from __future__ import annotations

import importlib.util
import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor

import optuna
import pytest
from helpers import ROOT, tiny_study

from agents.experiments.tuning import run_study
from agents.experiments.tuning_config import StudyConfig
from bot_env.validation import ConfigError


def tiny(out, **changes) -> StudyConfig:
    """One trial of helpers.tiny_study (MaskablePPO, 2048 steps, 5-decision episodes)."""
    return tiny_study(out, **{"trials": 1, **changes})


def _study_in_a_process(cfg: StudyConfig, command: str) -> int:
    """Run the study in this (worker) process; the number of trials it then holds."""
    import bot_env  # noqa: F401  (registers the env ids)

    return len(run_study(cfg, command=command).trials)


def test_two_processes_add_trials_to_one_study_through_its_url(tmp_path):
    url = f"sqlite:///{tmp_path / 'shared.db'}"  # an absolute path: sqlite:////...
    first = tiny(tmp_path / "a", storage=url)
    second = tiny(tmp_path / "b", storage=url, trials=2)  # another machine's folders
    context = multiprocessing.get_context("forkserver")
    with ProcessPoolExecutor(max_workers=1, mp_context=context) as pool:  # a fresh process
        assert pool.submit(_study_in_a_process, first, "on a").result() == 1
    with ProcessPoolExecutor(max_workers=1, mp_context=context) as pool:
        assert pool.submit(_study_in_a_process, second, "on b").result() == 2
    study = optuna.load_study(study_name=first.study_name, storage=url)
    assert len(study.trials) == 2  # b found a's trial and ran the one the budget lacked
    sessions = study.user_attrs["sessions"]
    assert [(s["command"], s["trials_run"]) for s in sessions] == [("on a", 1), ("on b", 1)]
    for cfg in (first, second):
        assert not (cfg.study_dir / "study.db").exists()  # the URL's database, not the default
        info = json.loads((cfg.study_dir / "study.json").read_text())
        assert info["storage"] == "sqlite:///<runs>/shared.db"  # tmp_path: outside the repo
    info = json.loads((second.study_dir / "study.json").read_text())
    assert [s["command"] for s in info["sessions"]] == ["on a", "on b"]
    assert info["trials"]["complete"] + info["trials"]["pruned"] == 2


@pytest.mark.parametrize(
    ("storage", "message"),
    [
        ("not a url", "--storage: got 'not a url'; allowed: an SQLAlchemy database URL"),
        ("redis://host/0", r"--storage: got 'redis://host/0'; allowed: .*databases: \['sqlite'"),
        ("sqlite://", "--storage: got 'sqlite://'; allowed"),
        ("sqlite:///:memory:", "--storage: got 'sqlite:///:memory:'; allowed"),
        ("sqlite:////no/such/folder/x.db", "--storage: got 'sqlite:////no/such/folder/x.db'"),
        ("postgresql+nosuch://u:secret@h/db", r"--storage: got 'postgresql\+nosuch://u:\*\*\*@"),
    ],
)
def test_a_bad_storage_url_is_a_one_line_error(tmp_path, storage, message):
    with pytest.raises(ConfigError, match=message) as err:
        tiny(tmp_path, storage=storage).checked()
    assert "\n" not in str(err.value) and "secret" not in str(err.value)
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"backend": "dask"}, "backend: got 'dask'"),
        ({"ray_address": "h:6379"}, "--ray-address: got .*only with --backend ray"),
        ({"backend": "ray", "ray_address": "h:6379"}, "--storage: got None; allowed: a database"),
    ],
)
def test_bad_backend_settings_are_one_line_errors(tmp_path, changes, message):
    pytest.importorskip("ray")
    with pytest.raises(ConfigError, match=message):
        tiny(tmp_path, **changes).checked()


@pytest.mark.slow
def test_two_workers_on_ray_add_trials_to_one_study(tmp_path):
    ray = pytest.importorskip("ray")
    url = f"sqlite:///{tmp_path / 'shared.db'}"
    cfg = tiny(tmp_path / "out", storage=url, trials=2, workers=2, backend="ray")
    study = run_study(cfg, command="on ray")
    assert not ray.is_initialized()  # the Ray started for the trials was shut down
    assert len(study.trials) == 2
    (session,) = study.user_attrs["sessions"]
    assert session["workers"] == 2 and session["trials_run"] == 2
    assert len(set(session["sampler_seeds"])) == 2


def test_a_database_that_cannot_be_opened_is_a_one_line_error(tmp_path):
    (tmp_path / "a_folder.db").mkdir()  # a folder where the database file should be
    cfg = tiny(tmp_path / "out", storage=f"sqlite:///{tmp_path / 'a_folder.db'}")
    with pytest.raises(ConfigError, match=r"--storage: got .*allowed: a database") as err:
        run_study(cfg)
    assert "\n" not in str(err.value)


def test_the_recorded_command_is_portable_and_hides_the_password(tmp_path):
    spec = importlib.util.spec_from_file_location("tune_rl", ROOT / "scripts" / "tune_rl.py")
    assert spec is not None and spec.loader is not None
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    words = ["--algo", "ppo", "--out", str(tmp_path / "runs" / "tuning")]
    words += ["--config", str(ROOT / "configs" / "agents" / "ppo.yaml")]
    words += ["--storage", "postgresql://me:secret@db.example:5432/studies"]
    words += [f"--enqueue-best-of={tmp_path / 'runs' / 'other'}"]
    assert script.recorded_command(words) == (
        "python scripts/tune_rl.py --algo ppo --out <runs>/tuning --config "
        "configs/agents/ppo.yaml --storage postgresql://me:***@db.example:5432/studies "
        "--enqueue-best-of=<runs>/other"
    )
