"""scripts/paired_test.py: A − B over common episodes, RL models averaged per algorithm."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "paired_test.py"
ENV = "bot_env/Scenario1-v0"


def _write_run(folder: Path, costs: dict[str, list[float]], env: str = ENV) -> None:
    lines = [
        json.dumps({"env_id": env, "agent": agent, "seed": 5000 + i, "mean_cost": c})
        for agent, values in costs.items()
        for i, c in enumerate(values)
    ]
    (folder / "episodes.jsonl").write_text("\n".join(lines) + "\n")


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(SCRIPT), *args], capture_output=True, text=True, check=False
    )


def test_the_difference_of_an_algorithm_is_that_of_its_models_mean(tmp_path):
    rng = np.random.default_rng(3)
    greedy = list(70 + rng.normal(0, 1, 8))
    model_0, model_1 = list(71 + rng.normal(0, 1, 8)), list(72 + rng.normal(0, 1, 8))
    _write_run(tmp_path, {"greedy": greedy, "ppo[0]": model_0, "ppo[1]": model_1})
    out = _run(str(tmp_path), ENV, "ppo:greedy")
    assert out.returncode == 0, out.stderr
    diff = (np.array(model_0) + np.array(model_1)) / 2 - np.array(greedy)
    half = stats.t.ppf(0.975, diff.size - 1) * diff.std(ddof=1) / np.sqrt(diff.size)
    p = stats.ttest_1samp(diff, 0.0).pvalue
    expected = f"ppo − greedy: {diff.mean():+.3f} ± {half:.3f} dB/step (p = {p:.2g}, n = 8)"
    assert expected in out.stdout


def test_only_the_seeds_both_ran_are_paired(tmp_path):
    _write_run(tmp_path, {"a": [1.0, 2.0, 4.0], "b": [0.0, 0.5]})
    out = _run(str(tmp_path), ENV, "a:b")
    assert "a − b: +1.250" in out.stdout and "n = 2" in out.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ((ENV, "a:c"), "pair: no agent 'c'; allowed: a, b"),
        ((ENV, "a-b"), "pair: got 'a-b'; allowed: A:B"),
        (("bot_env/Scenario2-v0", "a:b"), "env: bot_env/Scenario2-v0 has no episodes"),
    ],
)
def test_bad_input_is_named(tmp_path, args, message):
    _write_run(tmp_path, {"a": [1.0, 2.0], "b": [0.0, 0.5]})
    out = _run(str(tmp_path), *args)
    assert out.returncode != 0 and message in out.stderr
