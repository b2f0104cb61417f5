"""Outputs of ``bot eval``, ``bot compare``, ``bot render`` and ``bot field``.

``--out`` is checked before any work; a run folder that is not empty needs ``--overwrite`` or
``--resume``; an interrupted run keeps its finished episodes (``episodes.jsonl``) and a
resumed one writes what an uninterrupted run writes.
"""

from __future__ import annotations

import fnmatch
import json
import math

import pytest

from agents.cli import main
from agents.experiments import evaluation
from agents.experiments.outputs import EPISODES_FILE, OUTPUT_PATTERNS, RUN_FILE

ENV = "bot_env/Scenario1-v0"
EVAL = ["eval", "--env", ENV, "--agent", "greedy", "--agent", "oracle", "--episodes", "3"]
EVAL += ["--no-progress", "--workers", "1"]  # one process: the episodes can be counted
# summary columns that are measured times (they differ between runs, nothing else may)
TIMINGS = {"decision_p50_ms", "decision_p95_ms", "decision_max_ms", "compute_per_episode_s"}
TIMINGS |= {"replan_p50_s", "decision_p50_s", "decision_p95_s", "replan_p95_s"}
TIMINGS |= {"decision_total_s", "decision_max_s"}


class Interrupted(Exception):
    """What the fixture raises to stop a run in the middle of an episode."""


class Played(list):
    """The (agent, seed) of the episodes played; the next one after ``stop_after`` raises."""

    stop_after: int | None = None


@pytest.fixture
def played(monkeypatch):
    """The episodes played in this process (:class:`Played`)."""
    calls = Played()
    real = evaluation.play_episode

    def counting(env, agent, seed, env_id="", **kwargs):
        if calls.stop_after is not None and len(calls) >= calls.stop_after:
            raise Interrupted
        calls.append((agent.name, int(seed)))
        return real(env, agent, seed, env_id, **kwargs)

    monkeypatch.setattr(evaluation, "play_episode", counting)
    return calls


def _error_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    return err


def _comparable(path) -> list[dict]:
    """A JSON list of rows without the measured times, NaN as a string (NaN != NaN)."""
    return [
        {
            k: "nan" if isinstance(v, float) and math.isnan(v) else v
            for k, v in row.items()
            if k not in TIMINGS
        }
        for row in json.loads(path.read_text())
    ]


def _ours(folder) -> list[str]:
    """The files of ``folder`` that --overwrite would delete."""
    return [
        p.name
        for p in folder.iterdir()
        if any(fnmatch.fnmatchcase(p.name, pat) for pat in OUTPUT_PATTERNS)
    ]


def _experiment(tmp_path) -> str:
    path = tmp_path / "exp.yaml"
    path.write_text(
        f"envs: [{ENV}]\nagents: [greedy, oracle]\nreference: greedy\nseed: 5000\n"
        "episodes: 2\nmedia: {agent: greedy, animations: false}\n"
    )
    return str(path)


@pytest.fixture
def afile(tmp_path):
    path = tmp_path / "results.txt"
    path.write_text("not a folder")
    return path


def test_eval_and_compare_refuse_an_out_under_a_file_before_any_work(
    tmp_path, afile, played, capsys
):
    out = afile / "eval"
    assert main([*EVAL, "--out", str(out)]) == 2
    err = _error_line(capsys)
    assert "out: got" in err and str(out) in err and f"{afile} is a file" in err
    argv = ["compare", "--config", _experiment(tmp_path), "--no-progress", "--workers", "1"]
    assert main([*argv, "--out", str(out)]) == 2
    err = _error_line(capsys)
    assert "out: got" in err and str(out) in err and f"{afile} is a file" in err
    assert played == []  # no episode was run


def test_render_checks_out_and_save_record_before_the_episode(tmp_path, afile, played, capsys):
    argv = ["render", "--env", ENV, "--agent", "no_control", "--every", "40"]
    assert main([*argv, "--out", str(afile / "a.gif")]) == 2
    err = _error_line(capsys)
    assert "out: got" in err and str(afile / "a.gif") in err and "is a file" in err
    bad_record = afile / "ep.npz"
    assert main([*argv, "--out", str(tmp_path / "a.gif"), "--save-record", str(bad_record)]) == 2
    err = _error_line(capsys)
    assert "save_record: got" in err and str(bad_record) in err
    assert played == []
    assert main(["render", "--record", str(tmp_path / "none.npz"), "--out", str(afile / "b.gif")])
    assert "out: got" in _error_line(capsys)  # before the record is read
    assert not (tmp_path / "a.gif").exists()


def test_field_checks_out_before_computing_the_field(tmp_path, afile, capsys, monkeypatch):
    from bot_env.acoustics.loss_model import TransmissionLossModel

    def not_now(*args, **kwargs):
        raise AssertionError("the field was computed before --out was checked")

    monkeypatch.setattr(TransmissionLossModel, "field", not_now)
    argv = ["field", "--frequency", "50", "--max-range", "3000", "--max-depth", "300"]
    assert main([*argv, "--out", str(tmp_path / "d.txt")]) == 2
    err = _error_line(capsys)
    assert "out: got" in err and "d.txt" in err and "'.png'" in err and "'.pdf'" in err
    assert main([*argv, "--out", str(afile / "d.png")]) == 2
    err = _error_line(capsys)
    assert str(afile / "d.png") in err and "is a file" in err


def test_eval_refuses_a_used_folder_and_overwrite_removes_only_its_files(tmp_path, played, capsys):
    out = tmp_path / "e"
    out.mkdir()
    stale = out / "episode_Scenario3-v0_mdp_seed0.png"  # a figure of another, older run
    stale.write_bytes(b"old")
    (out / "notes.txt").write_text("the user's")
    assert main([*EVAL, "--out", str(out)]) == 2
    err = _error_line(capsys)
    assert str(out) in err and "--overwrite" in err and "--resume" in err
    assert played == []
    assert main([*EVAL, "--out", str(out), "--overwrite"]) == 0
    assert not stale.exists() and (out / "notes.txt").read_text() == "the user's"
    assert "removed 1 files" in capsys.readouterr().out
    # every file the run wrote is one --overwrite knows (else a later run would leave it stale)
    assert sorted(_ours(out)) == sorted(p.name for p in out.iterdir() if p.name != "notes.txt")
    lines = (out / EPISODES_FILE).read_text().splitlines()
    assert sorted((d["agent"], d["seed"]) for d in map(json.loads, lines)) == sorted(played)


def test_an_interrupted_eval_resumes_to_the_outputs_of_an_uninterrupted_one(
    tmp_path, played, capsys
):
    fresh, cut = tmp_path / "fresh", tmp_path / "cut"
    assert main([*EVAL, "--out", str(fresh)]) == 0
    played.clear()
    played.stop_after = 3  # killed during the 4th episode
    with pytest.raises(Interrupted):
        main([*EVAL, "--out", str(cut)])
    journal = cut / EPISODES_FILE
    kept = journal.read_bytes()
    assert len(kept.splitlines()) == 3  # the finished episodes survived
    journal.write_bytes(kept + kept[:50])  # and a line cut half-way by the crash
    assert not (cut / "summary.json").exists()
    played.clear()
    played.stop_after = None
    assert main([*EVAL, "--out", str(cut)]) == 2  # not without --resume
    capsys.readouterr()
    assert main([*EVAL, "--out", str(cut), "--resume"]) == 0
    assert "resuming" in capsys.readouterr().out
    # the three oracle episodes, and greedy's first again for the figure's record
    assert sorted(played) == [
        ("greedy", 5000),
        ("oracle", 5000),
        ("oracle", 5001),
        ("oracle", 5002),
    ]
    assert journal.read_bytes().startswith(kept)
    assert len(journal.read_text().splitlines()) == 6  # each episode once
    for name in ("episodes.json", "summary.json"):
        assert _comparable(cut / name) == _comparable(fresh / name), name
    png = "episode_Scenario1-v0_greedy_seed5000.png"
    assert (cut / png).read_bytes() == (fresh / png).read_bytes()
    assert sorted(p.name for p in cut.iterdir()) == sorted(p.name for p in fresh.iterdir())


def test_resume_refuses_other_settings(tmp_path, played, capsys):
    out = tmp_path / "e"
    played.stop_after = 1
    with pytest.raises(Interrupted):
        main([*EVAL, "--out", str(out)])
    played.stop_after = None
    played.clear()
    argv = [*EVAL[:-4], "4", *EVAL[-3:]]  # --episodes 4
    assert argv.count("4") == 1 and "3" not in argv
    assert main([*argv, "--out", str(out), "--resume"]) == 2
    err = _error_line(capsys)
    assert "resume" in err and "episodes was 3, now 4" in err and "--overwrite" in err
    assert main([*EVAL, "--out", str(out), "--resume", "--overwrite"]) == 2
    assert "one of them" in _error_line(capsys)
    assert played == []
    assert json.loads((out / RUN_FILE).read_text())["settings"]["episodes"] == 3


def test_an_interrupted_compare_resumes_to_the_outputs_of_an_uninterrupted_one(
    tmp_path, played, capsys
):
    argv = ["compare", "--config", _experiment(tmp_path), "--no-progress", "--workers", "1"]
    fresh, cut = tmp_path / "fresh", tmp_path / "cut"
    assert main([*argv, "--out", str(fresh)]) == 0
    assert sorted(_ours(fresh)) == sorted(p.name for p in fresh.iterdir())
    assert main([*argv, "--out", str(fresh)]) == 2  # a finished folder is not written over
    capsys.readouterr()
    played.clear()
    played.stop_after = 3
    with pytest.raises(Interrupted):
        main([*argv, "--out", str(cut)])
    assert len((cut / EPISODES_FILE).read_text().splitlines()) == 3
    played.clear()
    played.stop_after = None
    assert main([*argv, "--out", str(cut), "--resume"]) == 0
    # the figure's episodes (the drawn agent's and the oracle's beside it), and the missing one
    assert sorted(played) == [("greedy", 5000), ("oracle", 5000), ("oracle", 5001)]
    for name in ("episodes.json", "summary.json"):
        assert _comparable(cut / name) == _comparable(fresh / name), name
    assert sorted(p.name for p in cut.iterdir()) == sorted(p.name for p in fresh.iterdir())
