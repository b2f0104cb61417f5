"""The ``bot`` command line: field, eval and clear errors for misuse."""

import json
import re
import shutil
import subprocess
import sys

import pytest
from helpers import ROOT

from agents.cli import main
from agents.experiments.experiment import load_experiment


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
    assert re.search(r"\| bot_env/Scenario1-v0 +\| greedy +\| 2 +\|", table)  # tabulate pads
    for name in ("episodes.csv", "episodes.json", "summary.json", "report.md"):
        assert (out / name).exists()
    # the default first seed is the comparison's evaluation range (disjoint from RL training)
    seed = load_experiment("paper").seed
    assert list(out.glob(f"episode_Scenario1-v0_greedy_seed{seed}.png"))
    assert f"from seed {seed}" in (out / "report.md").read_text()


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


# ------------------------------------------------- results a user can trust (items 2, 4, 7)
PPO_S1 = ROOT / "models" / "ppo" / "bot_env_Scenario1-v0" / "0.zip"


def _error_line(capsys) -> str:
    """The one line ``bot`` printed on stderr (no traceback)."""
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    return err


def _eval(tmp_path, *argv: str) -> int:
    return main(["eval", *argv, "--episodes", "1", "--out", str(tmp_path / "e"), "--no-progress"])


def test_bot_eval_refuses_a_model_of_another_scenario(tmp_path, capsys):
    code = _eval(tmp_path, "--env", "bot_env/Scenario3-v0", "--agent", f"ppo:{PPO_S1}")
    assert code == 2
    err = _error_line(capsys)
    assert "bot_env/Scenario1-v0" in err and "bot_env/Scenario3-v0" in err
    assert not (tmp_path / "e").exists()


def test_bot_eval_refuses_seeds_the_model_was_trained_on(tmp_path, capsys):
    argv = ["--env", "bot_env/Scenario1-v0", "--agent", f"ppo:{PPO_S1}", "--seed", "3"]
    assert _eval(tmp_path, *argv) == 2
    err = _error_line(capsys)
    assert "seed" in err and "overlap" in err and "(0, 63)" in err
    assert str(load_experiment("paper").seed) in err  # the fix: the evaluation range


def test_bot_eval_negative_seed_is_a_clear_error(tmp_path, capsys):
    code = main(["eval", "--env", "bot_env/Scenario1-v0", "--seed=-1", "--out", str(tmp_path)])
    assert code == 2
    err = _error_line(capsys)
    assert "seed: got -1" in err and ">= 0" in err


def _copied_model(tmp_path, stats: bool, hashes: bool = True):
    models = tmp_path / "models"
    dest = models / "ppo" / "bot_env_Scenario1-v0"
    dest.mkdir(parents=True)
    shutil.copy(PPO_S1, dest / "0.zip")
    if stats:
        shutil.copy(PPO_S1.with_name("0.vecnormalize.pkl"), dest / "0.vecnormalize.pkl")
    records = json.loads((ROOT / "models" / "manifest.json").read_text())
    rec = next(r for r in records if r["model"] == "ppo/bot_env_Scenario1-v0/0.zip")
    rec = {k: v for k, v in rec.items() if hashes or not k.endswith("_sha256")}
    (models / "manifest.json").write_text(json.dumps([rec]))
    return dest / "0.zip"


def test_bot_eval_refuses_a_model_without_its_statistics(tmp_path, capsys):
    path = _copied_model(tmp_path, stats=False)
    assert _eval(tmp_path, "--env", "bot_env/Scenario1-v0", "--agent", f"ppo:{path}") == 2
    err = _error_line(capsys)
    assert "vecnormalize.pkl" in err and "--no-normalize" in err


@pytest.mark.parametrize("hashes", [True, False])  # refused by its hash, by the loader
def test_bot_eval_corrupt_statistics_are_one_line(tmp_path, capsys, hashes):
    path = _copied_model(tmp_path, stats=True, hashes=hashes)
    stats = path.with_name("0.vecnormalize.pkl")
    stats.write_bytes(b"\x80\x04garbage")
    assert _eval(tmp_path, "--env", "bot_env/Scenario1-v0", "--agent", f"ppo:{path}") == 2
    err = _error_line(capsys)
    assert str(stats) in err
    assert ("vecnormalize_sha256" in err) == hashes and ("could not be loaded" in err) != hashes


def test_bot_eval_no_normalize_without_a_model_is_an_error(tmp_path, capsys):
    code = _eval(tmp_path, "--env", "bot_env/Scenario1-v0", "--agent", "greedy", "--no-normalize")
    assert code == 2
    assert "no-normalize" in _error_line(capsys)


@pytest.mark.parametrize(
    ("yaml_text", "words"),
    [
        ("default: {n_step: 256}\n", ["n_step", "n_steps", "ppo"]),  # a typo, with the fix
        ("default: {learning_rate: 3e-4}\n", ["learning_rate", "'3e-4'", "number"]),  # a str
        ("default: {n_epochs: 2.5}\n", ["n_epochs", "2.5", "integer"]),
        ("default: {normalize_advantage: 1}\n", ["normalize_advantage", "true or false"]),
        ("default: {seed: 3}\n", ["seed", "--seed"]),
        ("default: {policy_kwargs: {net_arch: [8], lstm_hidden_size: 8}}\n", ["lstm_hidden_size"]),
        ("default: {normalize: 'yes'}\n", ["normalize", "'yes'"]),
        ("default: {policy: MlpLstmPolicy}\n", ["policy", "MlpLstmPolicy", "MlpPolicy"]),
    ],
)
def test_bot_train_checks_the_hyperparameters_before_training(tmp_path, capsys, yaml_text, words):
    config = tmp_path / "ppo.yaml"
    config.write_text(yaml_text)
    argv = ["train", "--algo", "ppo", "--env", "bot_env/Scenario1-v0", "--timesteps", "64"]
    code = main([*argv, "--config", str(config), "--out", str(tmp_path / "runs"), "--no-progress"])
    assert code == 2
    err = _error_line(capsys)
    for w in words:
        assert w in err, (w, err)
    assert not (tmp_path / "runs").exists()  # nothing written, nothing trained


def test_the_shipped_hyperparameters_pass_the_check():
    from agents.rl.algorithms import ALGOS
    from agents.rl.hyperparameters import (
        check_hyperparameters,
        load_hyperparameters,
        split_run_settings,
    )
    from bot_env.registration import SCENARIO_IDS

    for algo in ALGOS:
        for env_id in SCENARIO_IDS:
            settings, params = split_run_settings(algo, load_hyperparameters(algo, env_id))
            check_hyperparameters(algo, settings, params, "shipped")


def _experiment(tmp_path, rl: str) -> str:
    path = tmp_path / "exp.yaml"
    path.write_text(
        "envs: [bot_env/Scenario1-v0]\nagents: [greedy, oracle]\nreference: greedy\n"
        f"seed: 5000\nepisodes: 1\nmedia: {{agent: greedy, animations: false}}\n{rl}"
    )
    return str(path)


def test_bot_compare_manifest_record_without_seed(tmp_path, capsys):
    models = tmp_path / "models"
    models.mkdir()
    rec = {"algo": "ppo", "env": "bot_env/Scenario1-v0", "model": "ppo/x/0.zip"}
    (models / "manifest.json").write_text(json.dumps([rec]))
    config = _experiment(tmp_path, f"rl: {{models: {models}, algos: [ppo]}}\n")
    code = main(["compare", "--config", config, "--out", str(tmp_path / "c"), "--no-progress"])
    assert code == 2
    err = _error_line(capsys)
    assert "'seed'" in err and "manifest.json" in err


def test_bot_compare_models_without_an_rl_section_is_an_error(tmp_path, capsys):
    config = _experiment(tmp_path, "")
    argv = ["compare", "--config", config, "--models", str(ROOT / "models")]
    assert main([*argv, "--out", str(tmp_path / "c"), "--no-progress"]) == 2
    err = _error_line(capsys)
    assert "models" in err and "rl" in err
    argv = ["compare", "--models", str(ROOT / "models"), "--no-rl"]
    assert main([*argv, "--out", str(tmp_path / "c"), "--no-progress"]) == 2
    assert "--no-rl" in _error_line(capsys)


def test_bot_compare_ray_address_without_a_cluster(tmp_path, capsys, monkeypatch):
    ray = pytest.importorskip("ray")

    def no_cluster(*args, **kwargs):  # what ray.init(address="auto") raises with no cluster
        raise ConnectionError(
            "Could not find any running Ray instance. Please specify the one to connect to by "
            "setting `--address` flag or `RAY_ADDRESS` environment variable."
        )

    monkeypatch.setattr(ray, "init", no_cluster)
    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    # the agents are fine (checked elsewhere); skip building their env, here only Ray matters
    monkeypatch.setattr("agents.experiments.compare.check_agents", lambda *args: None)
    argv = ["compare", "--config", _experiment(tmp_path, ""), "--backend", "ray"]
    argv += ["--ray-address", "auto", "--workers", "1", "--out", str(tmp_path / "c")]
    assert main([*argv, "--no-progress"]) == 2
    err = _error_line(capsys)
    assert "ray-address" in err and "'auto'" in err and "ray start" in err
