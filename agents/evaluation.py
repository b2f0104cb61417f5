"""Evaluation with common random numbers: every agent sees the same seeds.

Episode ``i`` of an evaluation uses env seed ``seed + i`` and agent seed ``seed + i``, so the
targets' motion, the measurement noise and the detection draws are identical across agents
(the env draws them all at ``reset``) and paired differences are meaningful.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from scipy import stats

from agents.base import Agent, NoControl, RandomFeasible, unwrap
from agents.baselines import BestFixedDepth, CertaintyEquivalentMPC, ClairvoyantOracle, Greedy
from agents.planner import PlannerConfig, QuantizedMDPPlanner
from bot_env.validation import fail


def _paper_planner(env: gym.Env, seed: int) -> Agent:
    return QuantizedMDPPlanner(env, seed, PlannerConfig(mode="paper"))


AGENT_FACTORIES: dict[str, Callable[[gym.Env, int], Agent]] = {
    "no_control": NoControl,
    "random": RandomFeasible,
    "greedy": Greedy,
    "best_fixed_depth": BestFixedDepth,
    "ce_mpc": CertaintyEquivalentMPC,
    "mdp": QuantizedMDPPlanner,
    "mdp_paper": _paper_planner,
    "oracle": lambda env, seed: ClairvoyantOracle(env, seed),
}
REFERENCE_AGENT = "mdp"
ORACLE_AGENT = "oracle"


def make_agent(name: str, env: gym.Env, seed: int = 0) -> Agent:
    """An agent by name (see ``AGENT_FACTORIES``), or a trained RL policy as ``ALGO:PATH``
    (e.g. ``ppo:runs/ppo/bot_env_Scenario1-v0/0/model.zip``), bound to ``env``."""
    if ":" in name:
        from agents.rl import ALGOS, RLAgent

        algo, path = name.split(":", 1)
        if algo not in ALGOS:
            raise fail("agent", name, f"ALGO:PATH with ALGO in {list(ALGOS)}")
        return RLAgent(env, path, algo, seed)
    if name not in AGENT_FACTORIES:
        raise fail("agent", name, f"one of {sorted(AGENT_FACTORIES)} or ALGO:PATH")
    return AGENT_FACTORIES[name](env, seed)


@dataclass
class EpisodeResult:
    """Metrics of one episode (costs in dB, fractions in [0, 1], times in s)."""

    env_id: str
    agent: str
    seed: int
    steps: int
    mean_cost: float
    detection_fraction: float
    counter_detection_fraction: float
    tma_rmse_m: float
    decision_p50_s: float
    decision_p95_s: float
    replan_p50_s: float
    replan_p95_s: float
    replans: int
    forecast_cost: float
    replaced_fraction: float = 0.0
    decision_total_s: float = 0.0
    decision_max_s: float = 0.0


def run_episode(env: gym.Env, agent: Agent, seed: int, env_id: str = "") -> EpisodeResult:
    """Run one episode of ``agent`` from ``env.reset(seed=seed)`` and measure it."""
    base = unwrap(env)
    env.reset(seed=seed)
    agent.end_episode()
    n_dec, n_rep = len(agent.decision_times), len(agent.replan_times)
    costs, detected, counter, sq_err, replaced = [], [], [], [], []
    done = False
    while not done:
        _, _, term, trunc, info = env.step(agent.decide())
        done = term or trunc
        costs.append(info["cost"])
        replaced.append(bool(info["action_replaced"]))
        detected.append(np.mean(info["detected"]))
        counter.append(np.mean(info["counter_detected"]))
        if "tma_mean" in info:
            m, w = info["tma_mean"], info["true_target_states"]
            err2 = (m[:, 0] - w[:, 0]) ** 2 + (m[:, 2] - w[:, 2]) ** 2  # NaN: no track yet
            if np.isfinite(err2).any():
                sq_err.append(np.nanmean(err2))
    dec = np.array(agent.decision_times[n_dec:])
    rep = np.array(agent.replan_times[n_rep:])
    forecasts = getattr(agent, "forecasts", [])
    return EpisodeResult(
        env_id=env_id or (env.spec.id if env.spec else base.scenario.name),
        agent=agent.name,
        seed=int(seed),
        steps=len(costs),
        mean_cost=float(np.mean(costs)),
        detection_fraction=float(np.mean(detected)),
        counter_detection_fraction=float(np.mean(counter)),
        tma_rmse_m=float(math.sqrt(np.mean(sq_err))) if sq_err else float("nan"),
        decision_p50_s=float(np.percentile(dec, 50)),
        decision_p95_s=float(np.percentile(dec, 95)),
        replan_p50_s=float(np.percentile(rep, 50)) if rep.size else float("nan"),
        replan_p95_s=float(np.percentile(rep, 95)) if rep.size else float("nan"),
        replans=int(rep.size),
        forecast_cost=float(forecasts[0]) if forecasts else float("nan"),
        replaced_fraction=float(np.mean(replaced)),
        decision_total_s=float(dec.sum()),
        decision_max_s=float(dec.max()),
    )


_ENVS: dict[tuple[str, str], gym.Env] = {}


def _cached_env(env_id: str, env_kwargs: dict[str, Any] | None) -> gym.Env:
    """One env per (id, overrides) and process: building the world loads its TL fields."""
    key = (env_id, json.dumps(env_kwargs or {}, sort_keys=True, default=str))
    if key not in _ENVS:
        _ENVS[key] = gym.make(env_id, **(env_kwargs or {}))
    return _ENVS[key]


def run_episodes(
    env_id: str,
    agent: str,
    seeds: Sequence[int],
    env_kwargs: dict[str, Any] | None = None,
    label: str | None = None,
) -> list[EpisodeResult]:
    """One agent on the given seeds (a job of :func:`evaluate`; picklable by name).

    The agent is built anew for each episode with the episode's seed, so a result depends
    only on (env, agent, seed) and not on how the seeds are split into jobs.
    """
    env = _cached_env(env_id, env_kwargs)
    results = []
    for s in seeds:
        result = run_episode(env, make_agent(agent, env, s), s, env_id)
        if label is not None:
            result.agent = label
        results.append(result)
    return results


def evaluate(
    env_id: str,
    agent_names: Sequence[str | tuple[str, str]],
    episodes: int,
    seed: int = 0,
    progress: bool = True,
    env_kwargs: dict[str, Any] | None = None,
    *,
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
    chunk: int = 5,
) -> list[EpisodeResult]:
    """Every agent on the same ``episodes`` seeds ``seed .. seed + episodes - 1``.

    Parameters
    ----------
    env_id : str
        A registered env id.
    agent_names : sequence of str or (label, spec)
        Agent names for :func:`make_agent`; a ``(label, spec)`` pair reports ``spec`` (e.g.
        ``"ppo:models/ppo/.../0.zip"``) under ``label``.
    episodes, seed : int
        Episode ``i`` uses env and agent seed ``seed + i``.
    workers, backend, ray_address
        Where the jobs run (:func:`agents.parallel.run_jobs`); the results do not depend on
        it (only the measured times do).
    chunk : int
        Episodes per job.

    Returns
    -------
    list of EpisodeResult
        Ordered by agent, then seed.
    """
    pairs = [(a, a) if isinstance(a, str) else (str(a[0]), str(a[1])) for a in agent_names]
    env = _cached_env(env_id, env_kwargs)
    for _, spec in pairs:
        make_agent(spec, env)  # fail fast on a bad name or model
    return evaluate_jobs(
        {env_id: pairs},
        episodes,
        seed,
        progress=progress,
        env_kwargs=env_kwargs,
        workers=workers,
        backend=backend,
        ray_address=ray_address,
        chunk=chunk,
    )


def evaluate_jobs(
    pairs_by_env: dict[str, Sequence[tuple[str, str]]],
    episodes: int,
    seed: int = 0,
    *,
    progress: bool = True,
    env_kwargs: dict[str, Any] | None = None,
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
    chunk: int = 5,
) -> list[EpisodeResult]:
    """Several envs' ``(label, spec)`` agents on the same seeds, as one list of jobs.

    Returns
    -------
    list of EpisodeResult
        Ordered by env, agent, then seed (whatever order the jobs finish in).
    """
    from agents.parallel import run_jobs

    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise fail("episodes", episodes, "an integer >= 1")
    if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
        raise fail("chunk", chunk, "an integer >= 1")
    seeds = [seed + i for i in range(episodes)]
    chunks = [seeds[i : i + chunk] for i in range(0, len(seeds), chunk)]
    jobs = [
        (env_id, spec, part, env_kwargs, None if label == spec else label)
        for env_id, pairs in pairs_by_env.items()
        for label, spec in pairs
        for part in chunks
    ]
    parts = run_jobs(
        run_episodes,
        jobs,
        workers=workers,
        backend=backend,
        ray_address=ray_address,
        progress=progress,
        desc=" ".join(e.split("/")[-1] for e in pairs_by_env),
    )
    return [r for part in parts for r in part]


def mean_ci(x: np.ndarray, level: float = 0.95) -> tuple[float, float]:
    """Mean and half-width of its Student-t confidence interval (NaN for n = 1)."""
    x = np.asarray(x, dtype=float)
    if x.size < 2:
        return float(x.mean()), float("nan")
    half = stats.t.ppf(0.5 + level / 2, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size)
    return float(x.mean()), float(half)


def summarize(results: Sequence[EpisodeResult], reference: str = REFERENCE_AGENT) -> list[dict]:
    """One row per (env, agent): means with 95% CIs, regret against the oracle, and paired
    differences against ``reference`` (t-test p-value)."""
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
    return rows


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


def write_results(results: Sequence[EpisodeResult], rows: Sequence[dict], out: Path) -> None:
    """``episodes.csv``, ``episodes.json`` and ``summary.json`` in ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    records = [asdict(r) for r in results]
    (out / "episodes.json").write_text(json.dumps(records, indent=2))
    with open(out / "episodes.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(records[0]))
        writer.writeheader()
        writer.writerows(records)
    (out / "summary.json").write_text(json.dumps(list(rows), indent=2))
