"""The rliable-style aggregates: the interquartile mean and its stratified bootstrap CI.

The IQM is checked against :func:`scipy.stats.trim_mean` and a hand count of the middle half;
the bootstrap against the exact bootstrap distribution, enumerated over every resample of a
small two-stratum case; the summary's IQM columns against both, and for reproducibility.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy import stats

from agents.experiments.evaluation import EpisodeResult
from agents.experiments.statistics import (
    bootstrap_iqms,
    format_table,
    iqm,
    iqm_text,
    stratified_bootstrap_ci,
    summarize,
)


def _result(agent: str, seed: int, cost: float, env: str = "e") -> EpisodeResult:
    nan = float("nan")
    return EpisodeResult(env, agent, seed, 10, cost, 0.5, 0.0, nan, 0.0, 0.0, nan, nan, 0, nan)


def test_iqm_is_the_25_percent_trimmed_mean_of_the_pooled_scores():
    rng = np.random.default_rng(3)
    x = rng.standard_cauchy(40)  # heavy tails: the IQM must ignore them, the mean does not
    assert iqm(x) == pytest.approx(stats.trim_mean(x, 0.25))
    assert iqm(x) == pytest.approx(np.sort(x)[10:30].mean())  # 40 scores: drop 10 each end
    assert iqm(x.reshape(4, 10)) == pytest.approx(iqm(x))  # pooled over runs and tasks
    assert iqm([1.0, 2.0, 3.0, 1000.0]) == pytest.approx(2.5)
    assert np.isnan(iqm([]))


def _exact_bootstrap(strata: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Every stratified resample (ordered draws) and its probability: the IQMs, weights."""
    per_stratum = [list(itertools.product(x, repeat=x.size)) for x in strata]
    values = [iqm(np.concatenate(combo)) for combo in itertools.product(*per_stratum)]
    values_arr = np.array(values)
    return values_arr, np.full(values_arr.size, 1.0 / values_arr.size)


def test_stratified_bootstrap_matches_the_exact_bootstrap_distribution():
    # two strata of 3 and 4 scores: 3^3 * 4^4 = 6912 equally likely resamples
    strata = [np.array([0.0, 1.0, 5.0]), np.array([2.0, 2.5, 9.0, -4.0])]
    exact, w = _exact_bootstrap(strata)
    boot = bootstrap_iqms(strata, 40_000, np.random.default_rng(11))
    grid = np.unique(exact)
    exact_cdf = np.array([w[exact <= g].sum() for g in grid])
    mc_cdf = np.array([np.mean(boot <= g + 1e-12) for g in grid])
    assert np.max(np.abs(mc_cdf - exact_cdf)) < 0.01  # Kolmogorov distance; MC sd ~0.0025
    assert boot.mean() == pytest.approx(np.sum(w * exact), abs=0.02)
    # resampling is within strata: a replicate never has more than 3 draws of stratum 0,
    # so its IQM is never that of 7 draws of the single largest score 9
    assert boot.max() <= exact.max()
    lo, hi = stratified_bootstrap_ci(strata, reps=40_000, seed=11)
    exact_lo, exact_hi = np.quantile(exact, [0.025, 0.975])
    step = np.diff(grid).max()
    assert exact_lo - step <= lo <= exact_lo + step and exact_hi - step <= hi <= exact_hi + step


def test_unstratified_pooling_would_differ_from_stratified():
    """The strata matter: pooling two very different strata and resampling the pool gives a
    wider interval (stratum sizes vary between replicates) than resampling within each."""
    a, b = np.zeros(20), np.full(20, 10.0)
    lo, hi = stratified_bootstrap_ci([a, b], seed=0)
    assert (lo, hi) == (5.0, 5.0)  # every stratified replicate: 20 zeros and 20 tens
    plo, phi = stratified_bootstrap_ci([np.concatenate([a, b])], seed=0)
    assert plo < 5.0 < phi


def test_bootstrap_ci_is_seeded_and_covers_the_iqm():
    x = np.random.default_rng(5).gamma(2.0, 1.0, 60)
    ci = stratified_bootstrap_ci([x], seed=7)
    assert stratified_bootstrap_ci([x], seed=7) == ci  # same seed, same interval
    assert stratified_bootstrap_ci([x], seed=8) != ci
    assert ci[0] < iqm(x) < ci[1]
    assert stratified_bootstrap_ci([x], level=0.5, seed=7)[1] < ci[1]  # narrower at 50%
    assert all(np.isnan(stratified_bootstrap_ci([np.array([1.0])])))


def test_bootstrap_chunks_give_the_distribution_of_one_draw():
    """Large cells are resampled in chunks; the replicates are still the bootstrap's."""
    x = np.random.default_rng(2).normal(size=30_000)  # > 2e6 / 30000 = 66 replicates a chunk
    boot = bootstrap_iqms([x], 200, np.random.default_rng(0))
    assert boot.shape == (200,) and np.unique(boot).size == 200
    # the IQM's bootstrap sd for N(0, 1): about 1.1 / sqrt(n) (its asymptotic variance)
    assert 0.7 / np.sqrt(x.size) < boot.std() < 1.6 / np.sqrt(x.size)


def test_summary_rows_have_the_iqm_of_cost_and_regret_with_reproducible_cis():
    rng = np.random.default_rng(0)
    oracle = rng.normal(70, 1, 50)
    regret = rng.gamma(1.0, 1.0, 50)
    regret[:3] = 40.0  # three outlying episodes pull the mean, not the IQM
    results = [_result("oracle", s, c) for s, c in enumerate(oracle)]
    results += [_result("greedy", s, c + regret[s]) for s, c in enumerate(oracle)]
    rows = {r["agent"]: r for r in summarize(results, reference="oracle")}
    g = rows["greedy"]
    assert g["regret_iqm"] == pytest.approx(stats.trim_mean(regret, 0.25))
    assert g["cost_iqm"] == pytest.approx(stats.trim_mean(oracle + regret, 0.25))
    assert g["regret_iqm_lo"] < g["regret_iqm"] < g["regret_iqm_hi"] < g["regret"]
    assert "regret_iqm" not in rows["oracle"] and "cost_iqm" in rows["oracle"]
    # the same episodes in another order and with another cell beside: the same intervals
    other = [_result("random", s, c + 5) for s, c in enumerate(oracle)]
    again = {r["agent"]: r for r in summarize(other + results[::-1], reference="oracle")}
    for key in ("regret_iqm_lo", "regret_iqm_hi", "cost_iqm_lo", "cost_iqm_hi"):
        assert again["greedy"][key] == g[key]
    moved = {r["agent"]: r for r in summarize(results, reference="oracle", bootstrap_seed=1)}
    assert moved["greedy"]["regret_iqm_lo"] != g["regret_iqm_lo"]
    text = iqm_text(g, "regret", 3)
    assert text == f"{g['regret_iqm']:.3f} [{g['regret_iqm_lo']:.3f}, {g['regret_iqm_hi']:.3f}]"
    assert iqm_text(rows["oracle"], "regret") == "–"
    assert text in format_table(list(rows.values()), reference="oracle")
