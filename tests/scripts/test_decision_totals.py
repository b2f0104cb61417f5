"""scripts/decision_totals.py sums each agent's decision time over a run's episodes."""

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "decision_totals.py"
spec = importlib.util.spec_from_file_location("decision_totals", SCRIPT)
script = importlib.util.module_from_spec(spec)
spec.loader.exec_module(script)


def test_models_count_as_their_algorithm_and_rows_come_largest_first(tmp_path):
    rows = [
        ("bot_env/Scenario1-v0", "mdp", 2.0),
        ("bot_env/Scenario1-v0", "mdp", 3.0),
        ("bot_env/Scenario1-v0", "ppo[0]", 0.25),
        ("bot_env/Scenario1-v0", "ppo[1]", 0.5),
        ("bot_env/Scenario2-v0", "mdp", 10.0),
    ]
    lines = [json.dumps({"env_id": e, "agent": a, "decision_total_s": t}) for e, a, t in rows]
    (tmp_path / "episodes.jsonl").write_text("\n".join(lines) + "\n")
    assert script.decision_totals(tmp_path) == {("mdp",): (3, 15.0), ("ppo",): (2, 0.75)}
    by_env = script.decision_totals(tmp_path, by_env=True)
    assert list(by_env) == [
        ("bot_env/Scenario2-v0", "mdp"),
        ("bot_env/Scenario1-v0", "mdp"),
        ("bot_env/Scenario1-v0", "ppo"),
    ]
    assert by_env[("bot_env/Scenario1-v0", "mdp")] == (2, pytest.approx(5.0))


def test_the_command_prints_one_row_per_agent_and_the_total(tmp_path):
    line = {"env_id": "bot_env/Scenario1-v0", "agent": "greedy", "decision_total_s": 0.5}
    (tmp_path / "episodes.jsonl").write_text(json.dumps(line) + "\n")
    out = subprocess.run(
        [sys.executable, str(SCRIPT), str(tmp_path)], capture_output=True, text=True, check=True
    ).stdout
    assert "greedy" in out and "100.0%" in out and out.splitlines()[-1].split()[-1] == "0.5"
