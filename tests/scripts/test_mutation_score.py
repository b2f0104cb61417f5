"""scripts/mutation_score.py: mutmut's exit codes counted per module, listed mutants left out."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "mutation_score.py"
LISTED = "bot_env.costs.xǁHideFactorǁ__call____mutmut_3"  # one of the script's exclusions


def _meta(folder: Path, module: str, codes: dict[str, int | None]) -> None:
    path = folder / f"{module}.meta"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"exit_code_by_key": codes}), encoding="utf-8")


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(SCRIPT), *args], capture_output=True, text=True, check=False
    )


def test_score_leaves_out_the_listed_mutants(tmp_path):
    # costs: 4 killed (exit 1 or 3), 1 survived, 1 listed (survived), 1 not run
    codes = {f"bot_env.costs.x_f__mutmut_{i}": c for i, c in enumerate([1, 1, 3, 1, 0, None])}
    _meta(tmp_path, "bot_env/costs.py", {**codes, LISTED: 0})
    _meta(tmp_path, "agents/planning/dp.py", {"agents.planning.dp.x_g__mutmut_1": 1})
    out = _run("--mutants", str(tmp_path))
    assert out.returncode == 0, out.stderr
    rows = {line.split(" | ")[0].strip("| "): line for line in out.stdout.splitlines()}
    # module | mutants | equivalent | message-only | killed | survived | not run | score:
    # 4 / (7 - 1) and 5 / (8 - 1)
    assert rows["bot_env/costs.py"] == "| bot_env/costs.py | 7 | 1 | 0 | 4 | 1 | 1 | 66.7 |"
    dp = "| agents/planning/dp.py | 1 | 0 | 0 | 1 | 0 | 0 | 100.0 |"
    assert rows["agents/planning/dp.py"] == dp
    assert rows["all"] == "| all | 8 | 1 | 0 | 5 | 1 | 1 | 71.4 |"
    # the other listed mutants are not in these results: reported, as is a killed listed one
    assert "listed as excluded but not generated" in out.stderr


def test_a_killed_listed_mutant_is_reported(tmp_path):
    _meta(tmp_path, "bot_env/costs.py", {LISTED: 1})
    out = _run("--mutants", str(tmp_path))
    assert f"{LISTED}: listed as excluded but killed" in out.stderr


def test_no_results_is_an_error(tmp_path):
    out = _run("--mutants", str(tmp_path))
    assert out.returncode == 1 and "run `mutmut run` first" in out.stderr
    listed = _run("--list")
    assert listed.returncode == 0 and f"* `{LISTED}`: equivalent" in listed.stdout


def test_the_kernel_drivers_results_are_counted_as_their_own_modules(tmp_path):
    # scripts/mutate_kernels.py writes mutants/njit/<path>.meta in mutmut's format
    _meta(tmp_path, "njit/bot_env/sim/kernels.py", {"bot_env.sim.kernels.x_f__mutmut_1": 1})
    _meta(tmp_path, "bot_env/sim/core.py", {"bot_env.sim.core.x_g__mutmut_1": 0})
    out = _run("--mutants", str(tmp_path))
    assert "| njit/bot_env/sim/kernels.py | 1 | 0 | 0 | 1 | 0 | 0 | 100.0 |" in out.stdout
    assert "| bot_env/sim/core.py | 1 | 0 | 0 | 0 | 1 | 0 | 0.0 |" in out.stdout
    assert "| all | 2 | 0 | 0 | 1 | 1 | 0 | 50.0 |" in out.stdout
