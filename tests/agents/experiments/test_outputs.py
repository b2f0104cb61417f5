"""Output paths and run folders: checked before any work, resumable, overwritten with care."""

from __future__ import annotations

import dataclasses
import json
import math
import stat
import tempfile
from pathlib import Path

import pytest

from agents.experiments.evaluation import EpisodeResult
from agents.experiments.outputs import (
    EPISODES_FILE,
    OUTPUT_PATTERNS,
    RUN_FILE,
    check_out_dir,
    check_out_file,
    open_run_folder,
    read_episodes,
    sessions_sentence,
)
from bot_env.validation import ConfigError


def _result(agent: str, seed: int, cost: float = 70.0) -> EpisodeResult:
    nan = float("nan")
    return EpisodeResult("e", agent, seed, 40, cost, 1.0, 0.0, nan, 1e-4, 2e-4, nan, nan, 0, nan)


def _one_line(err: pytest.ExceptionInfo) -> str:
    message = str(err.value)
    assert "\n" not in message
    return message


def test_a_folder_under_a_regular_file_is_refused_and_nothing_is_created(tmp_path):
    afile = tmp_path / "results.txt"
    afile.write_text("x")
    for path in (afile / "eval", afile / "a" / "b"):
        with pytest.raises(ConfigError) as err:
            check_out_dir(path)
        message = _one_line(err)
        assert message.startswith("out: got ") and str(path) in message
        assert f"{afile} is a file" in message
    with pytest.raises(ConfigError, match=f"but {afile} is a file, not a folder"):
        check_out_dir(afile)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.txt"]
    assert check_out_dir(tmp_path / "new" / "deeper") == tmp_path / "new" / "deeper"
    assert not (tmp_path / "new").exists()  # a check creates nothing


def test_a_read_only_folder_is_refused(tmp_path, monkeypatch):
    """A folder without the write bit is refused, and so is a path under it: the probe is made
    in the nearest existing folder. Root ignores mode bits, so the probe's ``mkdtemp`` refuses
    as the kernel does for anyone else (a folder without the write bit), whoever runs it."""
    real = tempfile.mkdtemp

    def as_for_a_user(*args, dir=None, **kwargs):
        if dir is not None and not Path(dir).stat().st_mode & stat.S_IWUSR:
            raise PermissionError(13, "Permission denied")
        return real(*args, dir=dir, **kwargs)

    monkeypatch.setattr("tempfile.mkdtemp", as_for_a_user)
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        for path in (locked, locked / "eval"):
            with pytest.raises(ConfigError) as err:
                check_out_dir(path)
            message = _one_line(err)
            assert f"{locked} is not writable (Permission denied)" in message
            assert str(path) in message
    finally:
        locked.chmod(0o755)
    assert check_out_dir(locked / "eval") == locked / "eval"  # writable again


def test_a_folder_the_system_refuses_is_one_line_with_the_reason(tmp_path, monkeypatch):
    """What a read-only folder or file system does (here simulated: root ignores mode bits)."""

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr("tempfile.mkdtemp", refuse)
    with pytest.raises(ConfigError) as err:
        check_out_dir(tmp_path / "eval")
    message = _one_line(err)
    assert "not writable (Permission denied)" in message and str(tmp_path) in message


def test_output_files_check_suffix_folder_and_parent(tmp_path):
    afile = tmp_path / "f"
    afile.write_text("x")
    with pytest.raises(ConfigError, match=r"out: got .*x\.txt.*ending in one of \['\.png'\]"):
        check_out_file(tmp_path / "x.txt", [".png"])
    (tmp_path / "d.png").mkdir()
    with pytest.raises(ConfigError, match="existing folder"):
        check_out_file(tmp_path / "d.png", [".png"])
    with pytest.raises(ConfigError, match=f"{afile} is a file"):
        check_out_file(afile / "sub" / "a.png", [".png"], "save_record")
    assert check_out_file(tmp_path / "new" / "A.PNG", [".png"]).name == "A.PNG"  # case-blind
    assert not (tmp_path / "new").exists()


def test_a_non_empty_folder_needs_overwrite_or_resume(tmp_path):
    (tmp_path / "report.md").write_text("old")
    with pytest.raises(ConfigError) as err:
        open_run_folder(tmp_path)
    message = _one_line(err)
    assert str(tmp_path) in message and "report.md" in message
    assert "--overwrite" in message and "--resume" in message
    with pytest.raises(ConfigError, match="one of them"):
        open_run_folder(tmp_path, overwrite=True, resume=True)
    with pytest.raises(ConfigError, match=f"no {RUN_FILE}"):
        open_run_folder(tmp_path, resume=True)  # not the folder of one of our runs
    open_run_folder(tmp_path, overwrite=True)  # allowed, and removes nothing yet
    assert (tmp_path / "report.md").exists()
    assert open_run_folder(tmp_path / "new").path == tmp_path / "new"
    assert open_run_folder(tmp_path / "new2", resume=True).resume  # nothing to resume: fresh


def test_overwrite_removes_only_what_a_run_writes(tmp_path, capsys):
    ours = ["report.md", "summary.json", "episode_Scenario3-v0_mdp_seed7.png", EPISODES_FILE]
    theirs = ["notes.txt", "episode.gif", "report.md.bak"]
    for name in ours + theirs:
        (tmp_path / name).write_text("old")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "report.md").write_text("kept: not at the top level")
    folder = open_run_folder(tmp_path, overwrite=True)
    assert folder.start({"a": 1}) == {}
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == sorted([*theirs, "sub", RUN_FILE, EPISODES_FILE])
    assert (tmp_path / EPISODES_FILE).read_text() == ""  # the old episodes are gone
    assert (tmp_path / "sub" / "report.md").exists()
    printed = capsys.readouterr().out
    assert "removed 4 files" in printed and "notes.txt" in printed


def test_episodes_round_trip_exactly_and_a_cut_last_line_is_dropped(tmp_path):
    folder = open_run_folder(tmp_path / "run")
    folder.start({"seed": 1})
    results = [_result("greedy", 1, 1 / 3), _result("greedy", 2, 70.123456789012345)]
    folder.record(results[:1])
    folder.record(results[1:])
    done = read_episodes(folder.episodes_file)
    assert list(done) == [("e", "greedy", 1), ("e", "greedy", 2)]
    for key, r in zip(done, results, strict=True):
        a, b = dataclasses.asdict(done[key]), dataclasses.asdict(r)
        assert a.keys() == b.keys()
        for k in a:  # bit for bit, NaN included
            assert a[k] == b[k] or (math.isnan(a[k]) and math.isnan(b[k])), k
    data = folder.episodes_file.read_bytes()
    folder.episodes_file.write_bytes(data + data[:40])  # a crash while writing line 3
    assert list(read_episodes(folder.episodes_file)) == list(done)
    assert folder.episodes_file.read_bytes() == data  # cut, so the next line starts clean
    folder.record([_result("greedy", 3)])
    assert len(read_episodes(folder.episodes_file)) == 3


def test_a_corrupt_line_names_the_file_and_line(tmp_path):
    path = tmp_path / EPISODES_FILE
    good = json.dumps(dataclasses.asdict(_result("a", 1)))
    path.write_text(good + "\n" + '{"env_id": "e"}\n' + good + "\n")
    with pytest.raises(ConfigError, match=f"{EPISODES_FILE} line 2 is not an episode result"):
        read_episodes(path)


def test_resume_refuses_another_run_and_reads_the_finished_episodes(tmp_path, capsys):
    settings = {"command": "bot eval", "episodes": 3, "agents": [("greedy", "greedy")]}
    first = open_run_folder(tmp_path)
    first.start(settings)
    first.record([_result("greedy", 1)])
    changed = {**settings, "episodes": 4}
    with pytest.raises(ConfigError) as err:
        open_run_folder(tmp_path, resume=True).start(changed)
    message = _one_line(err)
    assert "episodes was 3, now 4" in message and "agents" not in message
    done = open_run_folder(tmp_path, resume=True).start(settings)  # tuples read back as lists
    assert list(done) == [("e", "greedy", 1)]
    assert "1 finished episodes" in capsys.readouterr().out


def test_output_patterns_are_plain_file_names():
    assert all("/" not in p for p in OUTPUT_PATTERNS)
    assert RUN_FILE in OUTPUT_PATTERNS and EPISODES_FILE in OUTPUT_PATTERNS


def test_sessions_are_recorded_and_told_as_one_run_or_a_resumed_one(tmp_path):
    """run.json keeps each session (the start, then every --resume) with its wall time and
    episodes, and the report header says which: one run, or the sessions it took."""
    settings = {"command": "bot compare", "episodes": 3}
    first = open_run_folder(tmp_path)
    first.start(settings)
    first.finish_session(100.4, episodes_run=2)
    assert [s["episodes_at_start"] for s in first.sessions()] == [0]
    told = sessions_sentence(first.sessions(), 0.0)
    assert told == "100 s wall time in one session (not resumed)"
    again = open_run_folder(tmp_path, resume=True)
    again.start(settings)
    again.finish_session(20.0, episodes_run=1)
    sessions = again.sessions()
    assert [(s["elapsed_s"], s["episodes_run"]) for s in sessions] == [(100.4, 2), (20.0, 1)]
    text = sessions_sentence(sessions, 0.0)
    assert "120 s wall time in 2 sessions (100 s + 20 s" in text and "resumed 1 time" in text
    assert json.loads((tmp_path / RUN_FILE).read_text())["settings"] == settings
    assert "not recorded" in sessions_sentence([], 42.0)
