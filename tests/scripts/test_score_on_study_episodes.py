"""scripts/score_on_study_episodes.py: agents on exactly a study's held-out episodes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import bot_env  # noqa: F401
from agents.experiments.evaluation import run_episode
from agents.registry import make_agent

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "score_on_study_episodes.py"


def test_it_scores_the_agents_on_the_studys_seeds_and_env_options(tmp_path):
    info = {
        "env": "bot_env/Scenario1-v0",
        "env_kwargs": {"horizon_steps": 5},
        "seeds": {"evaluation": [1_000_007, 1_000_009]},
        "best": {"number": 4, "value": 70.0},
    }
    (tmp_path / "study.json").write_text(json.dumps(info))
    out = subprocess.run(
        [sys.executable, str(SCRIPT), str(tmp_path), "--agent", "greedy", "--agent", "oracle"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    env = gym.make("bot_env/Scenario1-v0", horizon_steps=5)
    seeds = range(1_000_007, 1_000_010)
    for agent in ("greedy", "oracle"):
        cost = np.mean([run_episode(env, make_agent(agent, env, s), s).mean_cost for s in seeds])
        line = next(row for row in out.splitlines() if row.strip().startswith(agent))
        assert float(line.split()[1]) == pytest.approx(cost, abs=5e-4)
    assert "seeds 1000007-1000009" in out and "vs the first" in out
