"""scripts/train_baselines.py's command line: which env ids it accepts."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "train_baselines.py"


def _parse(*argv: str) -> subprocess.CompletedProcess:
    """Run the script's parser only (``--help`` after the flags: nothing is trained)."""
    return subprocess.run(
        [sys.executable, str(SCRIPT), *argv, "--help"], capture_output=True, text=True
    )


@pytest.mark.parametrize("env_id", ["bot_env/Scenario1-v0", "bot_env/Scenario5-v0"])
def test_every_registered_scenario_can_be_trained(env_id):
    assert _parse("--envs", env_id).returncode == 0


def test_an_unknown_env_id_is_refused_with_the_allowed_ones():
    done = _parse("--envs", "bot_env/Scenario9-v0")
    assert done.returncode == 2
    assert "bot_env/Scenario9-v0" in done.stderr and "bot_env/Scenario5-v0" in done.stderr
