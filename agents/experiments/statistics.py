"""Statistics of evaluation results: confidence intervals, paired differences, tables.

Means are reported with the half-width of a 95% Student-t interval over episodes; regret and
differences against a reference agent are paired over the episodes both ran (the same seeds,
so the same target motion and noise).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy import stats

from agents.experiments.evaluation import EpisodeResult
from agents.registry import ORACLE_AGENT, REFERENCE_AGENT


def mean_ci(x: np.ndarray, level: float = 0.95) -> tuple[float, float]:
    """Mean and half-width of its Student-t confidence interval (NaN for n = 1)."""
    x = np.asarray(x, dtype=float)
    if x.size < 2:
        return float(x.mean()), float("nan")
    half = stats.t.ppf(0.5 + level / 2, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size)
    return float(x.mean()), float(half)


def summarize(results: Sequence[EpisodeResult], reference: str = REFERENCE_AGENT) -> list[dict]:
    """One summary row per (env, agent).

    Means with 95% CIs, regret against the oracle, and paired differences against
    ``reference`` (t-test and Wilcoxon p-values).
    """
    rows = []
    by_key: dict[tuple[str, str], list[EpisodeResult]] = {}
    for r in results:
        by_key.setdefault((r.env_id, r.agent), []).append(r)
    for (env_id, agent), group in by_key.items():
        group = sorted(group, key=lambda r: r.seed)
        cost = np.array([r.mean_cost for r in group])
        row: dict[str, Any] = {"env": env_id, "agent": agent, "episodes": len(group)}
        row["cost"], row["cost_ci"] = mean_ci(cost)
        for other, key in ((ORACLE_AGENT, "regret"), (reference, "vs_reference")):
            ref = {r.seed: r.mean_cost for r in by_key.get((env_id, other), [])}
            paired = np.array([r.mean_cost - ref[r.seed] for r in group if r.seed in ref])
            if paired.size and other != agent:
                row[key], row[f"{key}_ci"] = mean_ci(paired)
                if key == "vs_reference" and paired.size > 1 and np.std(paired) > 0:
                    row["p_value"] = float(stats.ttest_1samp(paired, 0.0).pvalue)
                    if np.count_nonzero(paired) > 0:
                        row["p_wilcoxon"] = float(stats.wilcoxon(paired).pvalue)
        # the tail, not only the mean: p95 and worst episode of the cost and of the regret
        row["cost_p95"] = float(np.percentile(cost, 95))
        worst = int(np.argmax(cost))
        row["cost_worst"], row["cost_worst_seed"] = float(cost[worst]), int(group[worst].seed)
        oracle = {r.seed: r.mean_cost for r in by_key.get((env_id, ORACLE_AGENT), [])}
        regrets = np.array([r.mean_cost - oracle[r.seed] for r in group if r.seed in oracle])
        if regrets.size and agent != ORACLE_AGENT:
            row["regret_p95"] = float(np.percentile(regrets, 95))
            row["regret_worst"] = float(regrets.max())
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
        rows.append(row)
    _adjust_p_values(rows)
    return rows


def _adjust_p_values(rows: list[dict]) -> None:
    """Benjamini-Hochberg adjusted t-test p-values (``p_bh``), per env over its agents.

    Each scenario's table tests every agent against the reference: a family of comparisons,
    so a small p-value among many is expected by chance. :func:`scipy.stats.false_discovery_control`
    controls the false discovery rate over each env's family (scipy has no Holm step-down;
    BH is the common choice in RL reporting).
    """
    for env_id in {r["env"] for r in rows}:
        family = [r for r in rows if r["env"] == env_id and np.isfinite(r.get("p_value", np.nan))]
        if family:
            adjusted = stats.false_discovery_control([r["p_value"] for r in family])
            for r, q in zip(family, adjusted, strict=True):
                r["p_bh"] = float(q)


def _fmt(row: dict, key: str, digits: int = 2) -> str:
    if key not in row or not np.isfinite(row[key]):
        return "–"
    ci = row.get(f"{key}_ci")
    if ci is None or not np.isfinite(ci):
        return f"{row[key]:.{digits}f}"
    return f"{row[key]:.{digits}f} ± {ci:.{digits}f}"


def format_table(rows: Sequence[dict], reference: str = REFERENCE_AGENT) -> str:
    """A Markdown table of :func:`summarize`'s rows (``reference`` as in :func:`summarize`)."""
    head = (
        f"| env | agent | n | mean cost (dB) | regret vs oracle | vs {reference} (p) | "
        "detect % | counter-det % | TMA RMSE (m) | decision p50 (ms) | replan p50 (s) |"
    )
    lines = [head, "|" + "---|" * 11]
    for r in rows:
        vs = _fmt(r, "vs_reference")
        if "p_value" in r:
            vs += f" ({r['p_value']:.2g})"
        rmse = f"{r['tma_rmse_m']:.0f}" if np.isfinite(r["tma_rmse_m"]) else "–"
        rep = f"{r['replan_p50_s']:.3f}" if np.isfinite(r["replan_p50_s"]) else "–"
        lines.append(
            f"| {r['env']} | {r['agent']} | {r['episodes']} | {_fmt(r, 'cost')} | "
            f"{_fmt(r, 'regret')} | {vs} | {r['detection_pct']:.0f} | "
            f"{r['counter_detection_pct']:.0f} | {rmse} | {r['decision_p50_ms']:.2f} | {rep} |"
        )
    return "\n".join(lines)
