"""The report's row order: the oracle first, then the reference, then the experiment's order."""

from __future__ import annotations

import numpy as np

from agents.experiments.report_sections import report_order, scenario_table, summary_blocks
from agents.registry import ORACLE_AGENT

EXPERIMENT_ORDER = ["no_control", "greedy", "ce_mpc", "mdp", ORACLE_AGENT, "ppo", "dqn"]


def _row(agent: str) -> dict:
    row = {
        "agent": agent,
        "episodes": 5,
        "cost": 70.0,
        "cost_ci": 0.1,
        "detection_pct": 100.0,
        "counter_detection_pct": 0.0,
        "tma_rmse_m": float("nan"),
        "infeasible_pct": 0.0,
    }
    if agent != ORACLE_AGENT:
        row |= {"regret": 1.0, "regret_ci": 0.1}
    return row


def test_report_order_puts_the_oracle_then_the_reference_first():
    assert report_order(EXPERIMENT_ORDER, "mdp") == [
        ORACLE_AGENT,
        "mdp",
        "no_control",
        "greedy",
        "ce_mpc",
        "ppo",
        "dqn",
    ]
    # agents absent from the experiment are never added; each agent once
    assert report_order(["greedy", "mdp"], "ce_mpc") == ["greedy", "mdp"]
    assert report_order(["greedy", "greedy", ORACLE_AGENT], "greedy") == [ORACLE_AGENT, "greedy"]


def test_scenario_table_rows_follow_the_report_order():
    rows = {a: _row(a) for a in EXPERIMENT_ORDER}
    _, table = scenario_table(rows, EXPERIMENT_ORDER, "mdp")
    assert [r[0] for r in table] == report_order(EXPERIMENT_ORDER, "mdp")


def test_summary_table_rows_follow_the_documented_order():
    from agents.experiments.experiment import load_experiment

    config = load_experiment("paper")
    order = list(config.labels) + list(config.rl_algos)
    by_env = {e: {a: _row(a) for a in order} for e in config.envs}
    blocks = summary_blocks(config, by_env, order)
    (table,) = [b for b in blocks if b[0] == "table"]
    names = [r[0].strip("*") for r in table[2]]
    assert names[:2] == [ORACLE_AGENT, config.reference]
    assert names == report_order(order, config.reference)
    text = " ".join(b[1] for b in blocks if b[0] == "p")
    assert "oracle first" in text and f"`{config.reference}`" in text
    assert np.isfinite(by_env[config.envs[0]][ORACLE_AGENT]["cost"])
