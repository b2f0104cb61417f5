"""The regret decomposition: price of the unknown future + price of the estimate (issue 26)."""

from __future__ import annotations

import numpy as np
import pytest

from agents.experiments.evaluation import EpisodeResult
from agents.experiments.experiment import load_experiment
from agents.experiments.report_sections import decomposition_blocks, report_order, summary_blocks
from agents.experiments.statistics import mean_ci, summarize
from agents.registry import ORACLE_AGENT, PRESENT_STATE_AGENT

ENV = "bot_env/Scenario3-v0"


def _result(agent: str, seed: int, cost: float) -> EpisodeResult:
    nan = float("nan")
    return EpisodeResult(ENV, agent, seed, 10, cost, 0.5, 0.0, nan, 0.0, 0.0, nan, nan, 0, nan)


def _costs(n: int = 30) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(3)
    oracle = rng.normal(70, 1, n)
    present = oracle + rng.gamma(1.0, 0.2, n)  # a little above the bound
    return {
        ORACLE_AGENT: oracle,
        PRESENT_STATE_AGENT: present,
        "mdp": present + rng.gamma(4.0, 0.5, n),  # the estimate costs more
        "open_loop": present + rng.gamma(5.0, 0.5, n),
    }


def _rows(costs: dict[str, np.ndarray], drop_seed: int | None = None) -> dict[str, dict]:
    results = [
        _result(a, s, float(c))
        for a, cs in costs.items()
        for s, c in enumerate(cs)
        if not (a == PRESENT_STATE_AGENT and s == drop_seed)
    ]
    rows = summarize(results, reference="mdp", also_against=("open_loop",))
    return {r["agent"]: r for r in rows}


def test_vs_present_is_the_paired_difference_to_the_present_state_reference():
    costs = _costs()
    rows = _rows(costs, drop_seed=4)  # the pairing keeps the common seeds only
    keep = np.arange(costs["mdp"].size) != 4
    for agent in ("mdp", "open_loop", ORACLE_AGENT):
        expected = mean_ci(costs[agent][keep] - costs[PRESENT_STATE_AGENT][keep])
        assert (rows[agent]["vs_present"], rows[agent]["vs_present_ci"]) == pytest.approx(expected)
    assert "vs_present" not in rows[PRESENT_STATE_AGENT]
    assert not any(k.startswith("p_present") or k == "p_mdp_present" for k in rows["mdp"])


def test_the_two_prices_add_up_to_the_regret():
    rows = _rows(_costs())
    price_future = rows[PRESENT_STATE_AGENT]["regret"]
    price_estimate = rows["mdp"]["vs_present"]
    assert price_future > 0 and price_estimate > price_future
    assert price_future + price_estimate == pytest.approx(rows["mdp"]["regret"], abs=1e-12)


def test_a_privileged_reference_is_not_a_candidate_against_the_baselines():
    rows = _rows(_costs())
    for agent in (ORACLE_AGENT, PRESENT_STATE_AGENT):
        assert "vs_open_loop" not in rows[agent] and "p_bh_open_loop" not in rows[agent]
    assert "vs_open_loop" in rows["mdp"]


def test_without_the_reference_there_is_no_decomposition():
    costs = _costs()
    del costs[PRESENT_STATE_AGENT]
    rows = _rows(costs)
    assert not any("vs_present" in r for r in rows.values())
    config = load_experiment("paper")
    assert decomposition_blocks(config, {ENV: rows}) == []


def test_the_report_shows_the_decomposition_per_scenario():
    config = load_experiment("paper")
    rows = _rows(_costs())
    by_env = {e: (rows if e == ENV else {}) for e in config.envs}
    blocks = decomposition_blocks(config, by_env)
    (table,) = [b for b in blocks if b[0] == "table"]
    assert [r[0] for r in table[2]] == ["Scenario3-v0"]
    _, regret, future, estimate = table[2][0]
    assert regret.startswith(f"{rows['mdp']['regret']:+.3f}")
    assert future.startswith(f"{rows[PRESENT_STATE_AGENT]['regret']:+.3f}")
    assert estimate.startswith(f"{rows['mdp']['vs_present']:+.3f}")
    order = ["mdp", "open_loop", PRESENT_STATE_AGENT, ORACLE_AGENT]
    assert report_order(order, "mdp")[:3] == [ORACLE_AGENT, PRESENT_STATE_AGENT, "mdp"]
    summary = summary_blocks(config, by_env, order)
    assert ("h3", "Regret decomposition") in summary
