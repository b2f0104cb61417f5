"""Summary statistics: the tail columns and the multiple-comparison adjustment."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from agents.experiments.evaluation import EpisodeResult
from agents.experiments.statistics import summarize


def _result(agent: str, seed: int, cost: float, env: str = "e") -> EpisodeResult:
    nan = float("nan")
    return EpisodeResult(env, agent, seed, 10, cost, 0.5, 0.0, nan, 0.0, 0.0, nan, nan, 0, nan)


def _rows(costs: dict[str, list[float]]) -> dict[str, dict]:
    results = [_result(a, s, c) for a, cs in costs.items() for s, c in enumerate(cs)]
    return {r["agent"]: r for r in summarize(results, reference="mdp")}


def test_tail_columns_are_the_per_episode_p95_and_worst():
    rng = np.random.default_rng(0)
    oracle = rng.normal(70, 1, 40)
    greedy = oracle + rng.gamma(2.0, 1.0, 40)
    rows = _rows({"oracle": list(oracle), "mdp": list(oracle + 0.1), "greedy": list(greedy)})
    g = rows["greedy"]
    assert g["regret_p95"] == pytest.approx(np.percentile(greedy - oracle, 95))
    assert g["regret_worst"] == pytest.approx(np.max(greedy - oracle))
    assert g["cost_worst"] == pytest.approx(greedy.max())
    assert g["cost_worst_seed"] == int(np.argmax(greedy))
    assert g["cost_p95"] == pytest.approx(np.percentile(greedy, 95))
    assert "regret_p95" not in rows["oracle"]


def test_p_values_are_adjusted_within_each_env_by_benjamini_hochberg():
    rng = np.random.default_rng(1)
    base = rng.normal(70, 1, 30)
    costs = {"oracle": list(base - 1 + rng.normal(0, 0.1, 30)), "mdp": list(base)}
    for i, shift in enumerate((0.02, 0.3, 1.0)):
        costs[f"a{i}"] = list(base + shift + rng.normal(0, 1, 30))
    rows = _rows(costs)
    raw = [rows[a]["p_value"] for a in ("oracle", "a0", "a1", "a2")]
    expected = stats.false_discovery_control(raw)
    got = [rows[a]["p_bh"] for a in ("oracle", "a0", "a1", "a2")]
    np.testing.assert_allclose(got, expected)
    assert all(q >= p for q, p in zip(got, raw, strict=True))  # never smaller than raw
    assert "p_bh" not in rows["mdp"]  # the reference is not tested against itself


def test_also_against_gives_paired_differences_and_adjusted_p_values_per_baseline():
    rng = np.random.default_rng(2)
    base = rng.normal(70, 1, 30)
    costs = {
        "oracle": list(base - 1),
        "mdp": list(base),
        "open_loop": list(base + 0.5 + rng.normal(0, 0.2, 30)),
        "ppo": list(base + 0.7 + rng.normal(0, 0.3, 30)),
    }
    results = [_result(a, s, c) for a, cs in costs.items() for s, c in enumerate(cs)]
    rows = {r["agent"]: r for r in summarize(results, reference="mdp", also_against=["open_loop"])}
    diff = np.array(costs["ppo"]) - np.array(costs["open_loop"])
    assert rows["ppo"]["vs_open_loop"] == pytest.approx(diff.mean())
    half = stats.t.ppf(0.975, 29) * diff.std(ddof=1) / np.sqrt(30)
    assert rows["ppo"]["vs_open_loop_ci"] == pytest.approx(half)
    assert rows["ppo"]["p_open_loop"] == pytest.approx(stats.ttest_1samp(diff, 0).pvalue)
    family = ["mdp", "ppo"]  # not the oracle: a bound, not a candidate
    expected = stats.false_discovery_control([rows[a]["p_open_loop"] for a in family])
    np.testing.assert_allclose([rows[a]["p_bh_open_loop"] for a in family], expected)
    assert "vs_open_loop" not in rows["open_loop"]  # not against itself
    assert "vs_open_loop" not in rows["oracle"] and "p_bh_open_loop" not in rows["oracle"]
    elsewhere = [_result(a, s, c, env="f") for a in ("oracle", "mdp") for s, c in enumerate(base)]
    other_env = summarize(results + elsewhere, reference="mdp", also_against=["open_loop"])
    assert not any("vs_open_loop" in r for r in other_env if r["env"] == "f")  # it did not run
    # the reference's own tests are unchanged by the extra baseline
    plain = {r["agent"]: r for r in summarize(results, reference="mdp")}
    assert rows["ppo"]["p_bh"] == plain["ppo"]["p_bh"] and "vs_open_loop" not in plain["ppo"]
