"""scripts/diff_results.py: every non-timing difference of two result folders, or the largest."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "diff_results.py"


def _summary(folder: Path, rows: list[dict]) -> Path:
    folder.mkdir()
    (folder / "summary.json").write_text(json.dumps(rows))
    return folder


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(SCRIPT), *args], capture_output=True, text=True, check=False
    )


def _rows(cost: float, regret: float, decision_ms: float, other_cost: float = 70.0) -> list[dict]:
    return [
        {"env": "S1", "agent": "mdp", "cost": cost, "regret": regret, "decision_p50_ms": 1.0},
        {
            "env": "S1",
            "agent": "greedy",
            "cost": other_cost,
            "regret": 2.0,
            "decision_p50_ms": decision_ms,
        },
    ]


def test_identical_numbers_exit_zero_whatever_the_timings(tmp_path: Path) -> None:
    a = _summary(tmp_path / "a", _rows(68.0, 0.02, 1.0))
    b = _summary(tmp_path / "b", _rows(68.0, 0.02, 9.0))
    for extra in ((), ("--largest",)):
        done = _run(str(a), str(b), *extra)
        assert done.returncode == 0, done.stdout + done.stderr
        assert "0 differences" in done.stdout


def test_largest_gives_one_line_per_field_with_the_largest_change(tmp_path: Path) -> None:
    a = _summary(tmp_path / "a", _rows(68.0, 0.02, 1.0))
    b = _summary(tmp_path / "b", _rows(68.0 + 1e-12, 0.03, 1.0, other_cost=70.0 + 1e-13))
    full = _run(str(a), str(b))
    assert full.returncode == 1
    assert "'mdp'" in full.stdout and "cost" in full.stdout
    done = _run(str(a), str(b), "--largest")
    assert done.returncode == 1
    lines = [ln for ln in done.stdout.splitlines() if ln.startswith("summary.json:")]
    assert len(lines) == 2, done.stdout
    cost = next(ln for ln in lines if ": cost:" in ln)
    regret = next(ln for ln in lines if ": regret:" in ln)
    assert "2 of 2 rows differ" in cost  # the largest of the two is reported
    step = (68.0 + 1e-12) - 68.0  # the float 1e-12 becomes at 68
    assert f"largest |difference| {step:.3g}" in cost
    assert f"relative {step / (68.0 + 1e-12):.3g}" in cost
    assert f"largest |difference| {0.01:.3g}" in regret and f"relative {0.01 / 0.03:.3g}" in regret
