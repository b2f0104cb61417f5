"""benchmarks/train_throughput.py: each set-up trains with what it says it trains with."""

from __future__ import annotations

import pytest
from helpers import load_benchmark


def _train_throughput():
    return load_benchmark("train_throughput")


@pytest.mark.parametrize(
    ("setup", "vec", "n_envs", "config"),
    [
        ("before", "dummy", 8, "configs/agents/ppo.yaml"),
        ("after", "native", 64, "configs/agents/converged/ppo.yaml"),
    ],
)
def test_a_setup_trains_on_its_env_with_its_hyperparameters(setup, vec, n_envs, config):
    bench = _train_throughput()
    (chosen,) = [s for s in bench.SETUPS if s[0] == setup]
    short = {"n_steps": 16, "batch_size": 64, "n_epochs": 1}  # whole rollouts of 16 steps
    row = bench.measure("ppo", "bot_env/Scenario1-v0", 1000, chosen, hyperparams=short)
    assert (row["setup"], row["vec"], row["n_envs"], row["hyperparameters"]) == (
        setup,
        vec,
        n_envs,
        config,
    )
    # whole rollouts: at least the steps asked, a multiple of n_envs x n_steps
    assert row["timesteps"] >= 1000 and row["timesteps"] % n_envs == 0
    assert row["steps_per_s"] == pytest.approx(row["timesteps"] / row["wall_s"], rel=0.02)
