"""scripts/redraw_report.py rebuilds a `bot compare` run's report and summaries byte for byte.

A tiny comparison (scenario 1, greedy and the oracle, 2 episodes; with one RL algorithm's 3
models, and the same with ``--no-rl``) runs into tmp with this code; the script then redraws
it from the run folder's ``episodes.jsonl``, ``run.json`` and report header, and every file it
writes (report.md / .html, summary.json / .md, summary_rl_models.json, the charts) must be the
run's own, byte for byte. That pins the published report (docs/results/) to its episodes and
this code: the same episodes redrawn give the same numbers.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from helpers import ROOT

from agents.cli import main

SCRIPT = ROOT / "scripts" / "redraw_report.py"
EXPERIMENT = f"""
envs: [bot_env/Scenario1-v0]
agents: [greedy, oracle]
rl: {{models: {ROOT / "models"}, algos: [ppo]}}
seed: 7
episodes: 2
reference: greedy
media: {{agent: greedy, seed: 7, animations: false}}
"""


@pytest.mark.parametrize("rl", [True, False], ids=["ppo", "no-rl"])
def test_redraw_report_gives_the_runs_files_byte_for_byte(tmp_path: Path, rl: bool):
    config = tmp_path / "tiny.yaml"
    config.write_text(EXPERIMENT)
    run = tmp_path / "run"
    argv = ["compare", "--config", str(config), "--out", str(run), "--no-animations"]
    argv += ["--workers", "1", "--no-progress"] + ([] if rl else ["--no-rl"])
    assert main(argv) == 0
    out = tmp_path / "redrawn"
    done = subprocess.run(
        [sys.executable, str(SCRIPT), str(run), "--out", str(out)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    written = sorted(p.name for p in out.iterdir())
    expected = {"report.md", "report.html", "summary.json", "summary.md", "regret_Scenario1-v0.png"}
    if rl:
        expected |= {"summary_rl_models.json", "learning_Scenario1-v0.png"}
    assert set(written) == expected
    for name in written:
        assert (out / name).read_bytes() == (run / name).read_bytes(), name
    assert "ppo" in (run / "report.md").read_text() if rl else True


def test_media_redraws_the_runs_episode_figures_and_refuses_other_episodes(tmp_path: Path):
    """``--media`` replays the drawn episodes: equal to the run's, they draw the run's figure."""
    config = tmp_path / "tiny.yaml"
    config.write_text(EXPERIMENT)
    run = tmp_path / "run"
    argv = ["compare", "--config", str(config), "--out", str(run), "--no-animations"]
    assert main([*argv, "--workers", "1", "--no-progress", "--no-rl"]) == 0
    out = tmp_path / "redrawn"
    command = [sys.executable, str(SCRIPT), str(run), "--out", str(out), "--media"]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    figure = "episode_Scenario1-v0_greedy_seed7.png"
    assert (out / figure).read_bytes() == (run / figure).read_bytes()
    assert (out / "report.md").read_bytes() == (run / "report.md").read_bytes()
    # a run whose drawn episode is not what this code plays: refused, nothing drawn
    lines = (run / "episodes.jsonl").read_text().splitlines()
    tampered = [
        line.replace('"mean_cost": ', '"mean_cost": 1', 1)
        if '"agent": "greedy", "seed": 7,' in line
        else line
        for line in lines
    ]
    assert tampered != lines
    (run / "episodes.jsonl").write_text("\n".join(tampered) + "\n")
    other = tmp_path / "other"
    command = [sys.executable, str(SCRIPT), str(run), "--out", str(other), "--media"]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    assert done.returncode != 0
    assert "media: bot_env/Scenario1-v0 greedy seed 7 replayed" in done.stderr
    assert not (other / figure).exists()
