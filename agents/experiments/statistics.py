"""Statistics of evaluation results: confidence intervals, paired differences, tables.

Means with 95% Student-t intervals, differences paired over the common seeds, and the
interquartile mean with a 95% stratified-bootstrap interval (docs/results.md): :func:`iqm` is
rliable's ``metrics.aggregate_iqm``, :func:`stratified_bootstrap_ci` its
``get_interval_estimates(..., method="percentile")``.

Why not rliable itself (1.2.0, checked on 2026-12-16 against numpy 2.4 / scipy 1.17): with the
pandas 3 pip installs beside it, ``import rliable.library`` fails (its pinned arch 7.2 calls
pandas' changed ``deprecate_kwarg``); with pandas 2 its ``StratifiedBootstrap`` draws from
numpy's global ``np.random.choice``, so ``random_state=`` does not make a CI reproducible; it
loops in Python over the replicates (0.28 s against 0.04 s here for 2 000 replicates of 100
episodes); and it would bring pandas, statsmodels, seaborn and arch for two dozen lines.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy import stats

from agents.experiments.evaluation import EpisodeResult
from agents.experiments.report import markdown_table
from agents.registry import ORACLE_AGENT, PRESENT_STATE_AGENT, PRIVILEGED_AGENTS, REFERENCE_AGENT


def mean_ci(x: np.ndarray, level: float = 0.95) -> tuple[float, float]:
    """Mean and half-width of its Student-t confidence interval (NaN for n = 1)."""
    x = np.asarray(x, dtype=float)
    if x.size < 2:
        return float(x.mean()), float("nan")
    half = stats.t.ppf(0.5 + level / 2, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size)
    return float(x.mean()), float(half)


BOOTSTRAP_REPS = 10_000  # bootstrap replicates: the 2.5% and 97.5% points to about 1%
BOOTSTRAP_SEED = 0  # the summary's bootstrap seed (each cell its own stream of it)
IQM_CUT = 0.25  # the share trimmed from each end: the interquartile mean


def iqm(x: np.ndarray) -> float:
    """Interquartile mean of all values of ``x`` pooled (rliable's ``aggregate_iqm``).

    Parameters
    ----------
    x : array_like
        Scores of any shape (e.g. per-episode regrets, dB/step); flattened.

    Returns
    -------
    float
        :func:`scipy.stats.trim_mean` with a quarter cut from each end; NaN for no values.
    """
    x = np.asarray(x, dtype=float).ravel()
    return float(stats.trim_mean(x, IQM_CUT)) if x.size else float("nan")


def bootstrap_iqms(strata: Sequence[np.ndarray], reps: int, rng: np.random.Generator) -> np.ndarray:
    """IQMs of ``reps`` stratified bootstrap resamples of ``strata``.

    Parameters
    ----------
    strata : sequence of array_like
        One 1-D array of scores per stratum (e.g. a (scenario, agent) cell), sizes ``n_k``.
    reps : int
        Number of replicates.
    rng : numpy.random.Generator
        The source of the resampling indices.

    Returns
    -------
    numpy.ndarray, shape (reps,)
        Per replicate, the :func:`iqm` of ``n_k`` values drawn with replacement from each
        stratum ``k``, pooled.
    """
    arrays = [np.asarray(x, dtype=float).ravel() for x in strata]
    out = np.empty(reps)
    chunk = max(1, 2_000_000 // max(1, sum(x.size for x in arrays)))  # <= 16 MB of resamples
    for start in range(0, reps, chunk):
        n = min(chunk, reps - start)
        pooled = np.concatenate([x[rng.integers(0, x.size, size=(n, x.size))] for x in arrays], 1)
        out[start : start + n] = stats.trim_mean(pooled, IQM_CUT, axis=1)
    return out


def stratified_bootstrap_ci(
    strata: Sequence[np.ndarray],
    level: float = 0.95,
    reps: int = BOOTSTRAP_REPS,
    seed: int | Sequence[int] = BOOTSTRAP_SEED,
) -> tuple[float, float]:
    """Percentile confidence interval of the IQM by stratified bootstrap (as rliable's).

    Parameters
    ----------
    strata : sequence of array_like
        One 1-D array of scores per stratum; the IQM is of all of them pooled.
    level : float
        Coverage of the interval, in (0, 1).
    reps : int
        Bootstrap replicates.
    seed : int or sequence of int
        Seed of :func:`numpy.random.default_rng` (the same seed, the same interval).

    Returns
    -------
    (float, float)
        The ``(1 - level) / 2`` and ``(1 + level) / 2`` quantiles of the IQMs; NaN for < 2 scores.
    """
    if sum(np.size(x) for x in strata) < 2:
        return float("nan"), float("nan")
    boot = bootstrap_iqms(strata, reps, np.random.default_rng(seed))
    lo, hi = np.percentile(boot, [50 * (1 - level), 50 * (1 + level)])
    return float(lo), float(hi)


def _iqm_ci(row: dict[str, Any], key: str, x: np.ndarray, seed: int) -> None:
    """Set ``row[key + "_iqm"]``, ``_iqm_lo`` and ``_iqm_hi`` from ``x`` (a stream per cell)."""
    cell = zlib.crc32(f"{row['env']}|{row['agent']}|{key}".encode())
    row[f"{key}_iqm"] = iqm(x)
    row[f"{key}_iqm_lo"], row[f"{key}_iqm_hi"] = stratified_bootstrap_ci([x], seed=[seed, cell])


def summarize(
    results: Sequence[EpisodeResult],
    reference: str = REFERENCE_AGENT,
    bootstrap_seed: int = BOOTSTRAP_SEED,
    also_against: Sequence[str] = (),
) -> list[dict]:
    """One summary row per (env, agent).

    Means with 95% CIs, regret against the oracle, the paired difference against the
    known-present-state reference ``mdp_present`` where it ran (``vs_present``, ``vs_present_ci``:
    the price of the estimate), and paired differences against ``reference`` (t-test and
    Wilcoxon p-values); for each agent ``b`` of ``also_against``
    (e.g. ``open_loop``), ``vs_<b>``, ``vs_<b>_ci``, its t-test p-value ``p_<b>`` and that
    adjusted by Benjamini-Hochberg over the scenario's agents ``p_bh_<b>`` (absent in ``b``'s
    own row, the oracle's and where ``b`` did not run); the per-cell interquartile means of the
    per-episode cost and regret with 95% stratified-bootstrap CIs (``cost_iqm``,
    ``cost_iqm_lo``, ``cost_iqm_hi``; ``regret_iqm``...) from ``bootstrap_seed``.
    """
    by_key: dict[tuple[str, str], list[EpisodeResult]] = {}
    for r in results:
        by_key.setdefault((r.env_id, r.agent), []).append(r)
    rows = []
    for (env_id, agent), group in by_key.items():
        group = sorted(group, key=lambda r: r.seed)
        cost = np.array([r.mean_cost for r in group])
        row: dict[str, Any] = {"env": env_id, "agent": agent, "episodes": len(group)}
        row["cost"], row["cost_ci"] = mean_ci(cost)
        _iqm_ci(row, "cost", cost, bootstrap_seed)
        _paired_cells(row, group, by_key, reference, also_against)
        _tail_cells(row, cost, group, by_key, bootstrap_seed)
        _rate_and_time_cells(row, group)
        rows.append(row)
    adjust_p_values(rows)
    for b in also_against:
        adjust_p_values(rows, f"p_{b}", f"p_bh_{b}")
    return rows


def _paired_cells(
    row: dict[str, Any],
    group: list[EpisodeResult],
    by_key: dict[tuple[str, str], list[EpisodeResult]],
    reference: str,
    also_against: Sequence[str],
) -> None:
    """``row``'s paired differences (regret, ``vs_reference``, ``vs_<b>``) and their p-values."""
    env_id, agent = row["env"], row["agent"]
    against = [
        (ORACLE_AGENT, "regret"),
        (reference, "vs_reference"),
        (PRESENT_STATE_AGENT, "vs_present"),  # the price of the estimate, if it ran
    ]
    if agent not in PRIVILEGED_AGENTS:  # a bound or reference is not a candidate against them
        against += [(b, f"vs_{b}") for b in also_against]
    for other, key in against:
        ref = {r.seed: r.mean_cost for r in by_key.get((env_id, other), [])}
        paired = np.array([r.mean_cost - ref[r.seed] for r in group if r.seed in ref])
        if paired.size and other != agent:
            row[key], row[f"{key}_ci"] = mean_ci(paired)
            testable = paired.size > 1 and np.std(paired) > 0
            if key == "vs_reference" and testable:
                row["p_value"] = float(stats.ttest_1samp(paired, 0.0).pvalue)
                if np.count_nonzero(paired) > 0:
                    row["p_wilcoxon"] = float(stats.wilcoxon(paired).pvalue)
            elif key not in ("regret", "vs_present") and testable:
                row[f"p_{other}"] = float(stats.ttest_1samp(paired, 0.0).pvalue)


def _tail_cells(
    row: dict[str, Any],
    cost: np.ndarray,
    group: list[EpisodeResult],
    by_key: dict[tuple[str, str], list[EpisodeResult]],
    bootstrap_seed: int,
) -> None:
    """The tail, not only the mean: p95 and worst episode of the cost and of the regret."""
    env_id, agent = row["env"], row["agent"]
    row["cost_p95"] = float(np.percentile(cost, 95))
    worst = int(np.argmax(cost))
    row["cost_worst"], row["cost_worst_seed"] = float(cost[worst]), int(group[worst].seed)
    oracle = {r.seed: r.mean_cost for r in by_key.get((env_id, ORACLE_AGENT), [])}
    regrets = np.array([r.mean_cost - oracle[r.seed] for r in group if r.seed in oracle])
    if regrets.size and agent != ORACLE_AGENT:
        row["regret_p95"] = float(np.percentile(regrets, 95))
        row["regret_worst"] = float(regrets.max())
        _iqm_ci(row, "regret", regrets, bootstrap_seed)


def _rate_and_time_cells(row: dict[str, Any], group: list[EpisodeResult]) -> None:
    """Detection, counter-detection and infeasible %, TMA error, decision and replan times."""
    row["detection_pct"] = 100 * float(np.mean([r.detection_fraction for r in group]))
    row["counter_detection_pct"] = 100 * float(
        np.mean([r.counter_detection_fraction for r in group])
    )
    row["infeasible_pct"] = 100 * float(np.mean([r.replaced_fraction for r in group]))
    rmse = [r.tma_rmse_m for r in group if np.isfinite(r.tma_rmse_m)]
    row["tma_rmse_m"] = float(np.mean(rmse)) if rmse else float("nan")
    row["decision_p50_ms"] = 1000 * float(np.median([r.decision_p50_s for r in group]))
    row["decision_p95_ms"] = 1000 * float(np.max([r.decision_p95_s for r in group]))
    row["decision_max_ms"] = 1000 * float(np.max([r.decision_max_s for r in group]))
    row["compute_per_episode_s"] = float(np.mean([r.decision_total_s for r in group]))
    replans = [r.replan_p50_s for r in group if np.isfinite(r.replan_p50_s)]
    row["replan_p50_s"] = float(np.median(replans)) if replans else float("nan")
    forecasts = [(r.forecast_cost, r.mean_cost) for r in group if np.isfinite(r.forecast_cost)]
    if forecasts:
        row["forecast_cost"] = float(np.mean([f for f, _ in forecasts]))


def adjust_p_values(rows: list[dict], key: str = "p_value", out: str = "p_bh") -> None:
    """Benjamini-Hochberg adjusted t-test p-values ``key`` (into ``out``), per env over its agents.

    BH (:func:`scipy.stats.false_discovery_control`) is the common choice in RL reporting.
    """
    for env_id in {r["env"] for r in rows}:
        family = [r for r in rows if r["env"] == env_id and np.isfinite(r.get(key, np.nan))]
        if family:
            adjusted = stats.false_discovery_control([r[key] for r in family])
            for r, q in zip(family, adjusted, strict=True):
                r[out] = float(q)


def fmt_ci(x: float | None, ci: float | None = None, digits: int = 2, sign: bool = False) -> str:
    """``x`` to ``digits`` decimals (``sign``: signed), ``± ci`` if finite; ``–`` if no ``x``."""
    if x is None or not np.isfinite(x):
        return "–"
    text = f"{x:+.{digits}f}" if sign else f"{x:.{digits}f}"
    return f"{text} ± {ci:.{digits}f}" if ci is not None and np.isfinite(ci) else text


def iqm_text(row: dict, key: str, digits: int = 2) -> str:
    """``row``'s IQM of ``key`` with its 95% CI, ``"m [lo, hi]"``; ``–`` if absent."""
    m = row.get(f"{key}_iqm")
    if m is None or not np.isfinite(m):
        return "–"
    lo, hi = row.get(f"{key}_iqm_lo", np.nan), row.get(f"{key}_iqm_hi", np.nan)
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return f"{m:.{digits}f}"
    return f"{m:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def format_table(rows: Sequence[dict], reference: str = REFERENCE_AGENT) -> str:
    """A Markdown table of :func:`summarize`'s rows (``reference`` as in :func:`summarize`)."""
    header = ["env", "agent", "n", "mean cost (dB)", "regret vs oracle", "regret IQM [95% CI]"]
    header += [f"vs {reference} (p)", "detect %", "counter-det %", "TMA RMSE (m)"]
    header += ["decision p50 (ms)", "replan p50 (s)"]
    cells = []
    for r in rows:
        cost = [str(r["episodes"]), fmt_ci(r["cost"], r["cost_ci"])]
        cost += [fmt_ci(r.get("regret"), r.get("regret_ci")), iqm_text(r, "regret", 3)]
        vs = fmt_ci(r.get("vs_reference"), r.get("vs_reference_ci"))
        vs += f" ({r['p_value']:.2g})" if "p_value" in r else ""
        counts = [f"{r['detection_pct']:.0f}", f"{r['counter_detection_pct']:.0f}"]
        counts += [fmt_ci(r["tma_rmse_m"], None, 0), f"{r['decision_p50_ms']:.2f}"]
        rep = fmt_ci(r["replan_p50_s"], None, 3)
        cells.append([r["env"], r["agent"], *cost, vs, *counts, rep])
    return markdown_table(header, cells)
