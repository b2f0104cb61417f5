"""The ``bot`` command line: field, eval and clear errors for misuse."""

import subprocess
import sys

from agents.cli import main


def test_bot_field_draws_a_diagram(tmp_path, capsys):
    out = tmp_path / "d.png"
    code = main(
        [
            "field",
            "--ocean",
            "temperate",
            "--source-depth",
            "100",
            "--frequency",
            "50",
            "--max-range",
            "3000",
            "--max-depth",
            "300",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "computed" in capsys.readouterr().out
    main(
        [
            "field",
            "--ocean",
            "temperate",
            "--source-depth",
            "100",
            "--frequency",
            "50",
            "--max-range",
            "3000",
            "--max-depth",
            "300",
            "--out",
            str(out),
        ]
    )
    assert "loaded from cache" in capsys.readouterr().out


def test_bot_field_bad_input_is_a_clear_error(tmp_path, capsys):
    code = main(["field", "--source-depth", "5000", "--out", str(tmp_path / "x.png")])
    assert code == 2
    err = capsys.readouterr().err
    assert "source_depth" in err and "5000" in err and "Traceback" not in err


def test_import_bot_env_does_not_import_pyram():
    code = "import sys, bot_env, bot_env.acoustics.loss_model; print('pyram' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_bot_eval_writes_a_report(tmp_path, capsys):
    out = tmp_path / "eval"
    code = main(
        [
            "eval",
            "--env",
            "bot_env/Scenario1-v0",
            "--agent",
            "greedy",
            "--agent",
            "oracle",
            "--episodes",
            "2",
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    assert code == 0
    table = capsys.readouterr().out
    assert "| bot_env/Scenario1-v0 | greedy | 2 |" in table
    for name in ("episodes.csv", "episodes.json", "summary.json", "report.md"):
        assert (out / name).exists()
    assert list(out.glob("episode_Scenario1-v0_greedy_seed0.png"))


def test_bot_eval_rejects_unknown_agents_and_envs(tmp_path, capsys):
    assert main(["eval", "--env", "bot_env/Scenario9-v0", "--out", str(tmp_path)]) == 2
    assert "Scenario9" in capsys.readouterr().err
    assert (
        main(["eval", "--env", "bot_env/Scenario1-v0", "--agent", "genius", "--out", str(tmp_path)])
        == 2
    )
    err = capsys.readouterr().err
    assert "genius" in err and "mdp" in err


def test_bot_eval_refuses_a_repeated_agent(tmp_path, capsys):
    argv = ["eval", "--env", "bot_env/Scenario1-v0", "--agent", "greedy", "--agent", "greedy"]
    assert main([*argv, "--out", str(tmp_path / "x"), "--episodes", "1"]) == 2
    assert "repeated" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_every_benchmark_and_script_starts(tmp_path):
    """Each benchmark and script parses its arguments (imports and CLI, no long run)."""
    from helpers import ROOT

    for path in sorted([*(ROOT / "benchmarks").glob("*.py"), *(ROOT / "scripts").glob("*.py")]):
        if path.name == "common.py":
            continue
        out = subprocess.run(
            [sys.executable, str(path), "--help"], capture_output=True, text=True, cwd=tmp_path
        )
        assert out.returncode == 0, (path.name, out.stderr[-1500:])
