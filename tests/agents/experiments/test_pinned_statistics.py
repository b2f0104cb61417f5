"""The published p-values pinned to scipy: two-sided paired tests on the per-episode costs.

``p_value`` and ``p_wilcoxon`` of :func:`agents.experiments.statistics.summarize` are the
two-sided paired t-test (:func:`scipy.stats.ttest_rel`) and Wilcoxon signed-rank test
(:func:`scipy.stats.wilcoxon`) of an agent's mean cost per episode against the reference
agent's on the same seed (docs/results.md). One agent better and one worse than the reference,
so a one-sided test in either direction is caught.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from agents.experiments.evaluation import EpisodeResult
from agents.experiments.statistics import summarize


def _result(agent: str, seed: int, cost: float) -> EpisodeResult:
    nan = float("nan")
    return EpisodeResult("e", agent, seed, 10, cost, 0.5, 0.0, nan, 0.0, 0.0, nan, nan, 0, nan)


def test_p_value_and_p_wilcoxon_are_scipys_two_sided_paired_tests():
    rng = np.random.default_rng(7)
    n = 25
    seeds = rng.permutation(np.arange(100, 100 + n))  # not in order: pairing is by seed
    mdp = rng.normal(70.0, 2.0, n)
    costs = {
        "oracle": mdp - 1.0 - rng.gamma(1.0, 0.5, n),
        "mdp": mdp,
        "better": mdp - 0.3 + rng.normal(0.0, 1.0, n),
        "worse": mdp + 0.3 + rng.normal(0.0, 1.0, n),
    }
    results = [
        _result(agent, int(s), float(c))
        for agent, cs in costs.items()
        for s, c in zip(seeds, cs, strict=True)
    ]
    rng.shuffle(results)  # the order of the results does not matter either
    rows = {r["agent"]: r for r in summarize(results, reference="mdp")}
    for agent in ("oracle", "better", "worse"):
        t = stats.ttest_rel(costs[agent], costs["mdp"], alternative="two-sided")
        w = stats.wilcoxon(costs[agent], costs["mdp"], alternative="two-sided")
        assert rows[agent]["p_value"] == pytest.approx(t.pvalue, rel=1e-9), agent
        assert rows[agent]["p_wilcoxon"] == pytest.approx(w.pvalue, rel=1e-9), agent
        # the published difference is the agent's cost minus the reference's
        assert rows[agent]["vs_reference"] == pytest.approx(np.mean(costs[agent] - costs["mdp"]))
    assert "p_value" not in rows["mdp"] and "p_wilcoxon" not in rows["mdp"]


def test_p_values_pair_only_the_common_seeds():
    rng = np.random.default_rng(8)
    ref = rng.normal(70.0, 2.0, 20)
    cand = ref + 0.4 + rng.normal(0.0, 1.0, 20)
    results = [_result("mdp", s, float(c)) for s, c in enumerate(ref[:15])]  # seeds 0..14
    results += [_result("cand", s, float(c)) for s, c in enumerate(cand) if s >= 3]  # 3..19
    row = {r["agent"]: r for r in summarize(results, reference="mdp")}["cand"]
    common = slice(3, 15)
    t = stats.ttest_rel(cand[common], ref[common])
    w = stats.wilcoxon(cand[common], ref[common])
    assert row["p_value"] == pytest.approx(t.pvalue, rel=1e-9)
    assert row["p_wilcoxon"] == pytest.approx(w.pvalue, rel=1e-9)
