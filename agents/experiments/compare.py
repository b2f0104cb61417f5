"""``bot compare``: every agent, classical and learned, on every scenario, on common seeds.

:func:`run_compare` evaluates an experiment (:mod:`agents.experiments.experiment`), aggregates,
draws and writes the report. An RL algorithm's cost on an episode is the mean over its trained
models (one per training seed), so it stays paired with the other agents.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from contextlib import nullcontext
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

import bot_env
from agents.experiments.convergence import TailTrend, tail_trend
from agents.experiments.evaluation import (
    EpisodeResult,
    Evaluation,
    cached_env,
    run_evaluation,
    write_results,
)
from agents.experiments.experiment import ExperimentConfig
from agents.experiments.manifest import rl_specs
from agents.experiments.media import episode_media, media_stem
from agents.experiments.outputs import EpisodeKey, RunFolder, model_digests, open_run_folder
from agents.experiments.parallel import (
    check_backend,
    default_workers,
    probe_ray_address,
    ray_session,
    run_jobs,
)
from agents.experiments.report import Block, to_markdown, write_report
from agents.experiments.report_sections import (
    ScenarioSection,
    compute_blocks,
    fairness_text,
    header_blocks,
    scenario_blocks,
    summary_blocks,
)
from agents.experiments.reuse import record_of, reusable_episodes, spot_check
from agents.experiments.statistics import adjust_p_values, summarize
from agents.registry import ORACLE_AGENT, make_agent
from bot_env.record import EpisodeRecord
from bot_env.registration import check_env_ids
from bot_env.validation import ConfigError, as_int


@dataclass(frozen=True)
class ParallelSettings:
    """Where the jobs of a comparison run (its ``asdict``: keywords of ``run_jobs``)."""

    workers: int
    backend: str
    ray_address: str | None
    progress: bool


def run_compare(
    config: ExperimentConfig,
    out: Path,
    *,
    quick: bool = False,
    episodes: int | None = None,
    workers: int | None = None,
    backend: str = "local",
    ray_address: str | None = None,
    use_rl: bool = True,
    animations: bool | None = None,
    progress: bool = True,
    command: str = "bot compare",
    overwrite: bool = False,
    resume: bool = False,
    reuse: str | Path | None = None,
) -> dict[str, Any]:
    """Run the experiment and write the report into ``out``.

    Everything is checked before anything runs; the episode jobs and the figure jobs then go
    to one :func:`~agents.experiments.parallel.run_jobs` call each (one Ray session).
    ``overwrite``, ``resume`` as in :mod:`agents.experiments.outputs`; ``reuse``: an earlier
    run folder whose unchanged pairs' episodes are taken (:mod:`agents.experiments.reuse`).

    Returns
    -------
    dict
        ``rows`` (the summary rows), ``report`` (path of report.md), ``elapsed_s``.
    """
    t_start = time.perf_counter()
    folder = open_run_folder(out, overwrite=overwrite, resume=resume)
    workers = default_workers() if workers is None else workers
    check_backend(backend, workers)
    if backend == "ray":
        probe_ray_address(ray_address)  # at once, before the agents' envs are built
    plan = _plan(config, quick, episodes, animations, use_rl)
    out = Path(out)
    parallel = ParallelSettings(workers, backend, ray_address, progress)
    session = ray_session(workers, ray_address) if backend == "ray" else nullcontext()
    with session:
        done = _start(folder, plan, parallel, reuse, out)
        evaluation = _evaluate(config, plan.pairs_by_env, plan.n_episodes, parallel, folder, done)
        media = _draw_media(config, evaluation, plan.animate, parallel, out)
    rows, model_rows = _write_rows(config, evaluation, plan.rl_info, out)
    elapsed = time.perf_counter() - t_start
    folder.finish_session(elapsed, episodes_run=len(evaluation.results) - len(done))
    report = _write_compare_report(
        config, plan, rows, model_rows, media, folder, out, command, parallel, elapsed
    )
    return {"rows": rows, "report": report, "elapsed_s": time.perf_counter() - t_start}


@dataclass(frozen=True)
class _Plan:
    """What a comparison runs (:func:`_plan`); ``settings`` is what ``run.json`` records."""

    n_episodes: int
    animate: bool
    use_rl: bool
    rl_info: dict[str, dict[str, list[dict]]]
    pairs_by_env: dict[str, list[tuple[str, Any]]]
    digests: dict[str, str]
    seeds: range
    settings: dict[str, Any]


def _plan(
    config: ExperimentConfig,
    quick: bool,
    episodes: int | None,
    animations: bool | None,
    use_rl: bool,
) -> _Plan:
    """The episodes, envs, agents and models of the run, checked (every agent built once)."""
    n_episodes = config.quick_episodes if quick else config.episodes
    n_episodes = as_int(n_episodes if episodes is None else episodes, "episodes", ge=1)
    check_env_ids(list(config.envs), "envs")
    animate = config.media.animations if animations is None else animations
    use_rl = use_rl and bool(config.rl_algos) and config.rl_models is not None
    rl_info = {
        e: (rl_specs(config.rl_models, config.rl_algos, e) if use_rl else {})  # type: ignore[arg-type]
        for e in config.envs
    }
    pairs_by_env = {
        e: list(zip(config.labels, config.agents, strict=True))
        + [(m["label"], m["spec"]) for models in rl_info[e].values() for m in models]
        for e in config.envs
    }
    for e, pairs in pairs_by_env.items():  # fail fast: bad names, unreadable models
        check_agents(e, [spec for _, spec in pairs])
    digests = model_digests(s for pairs in pairs_by_env.values() for _, s in pairs)
    settings = {
        "command": "bot compare",
        "version": bot_env.__version__,
        "experiment": {k: v for k, v in asdict(config).items() if k != "source"},
        "episodes": n_episodes,
        "agents": pairs_by_env,
        "models": digests,
        "animations": animate,
    }
    seeds = range(config.seed, config.seed + n_episodes)
    return _Plan(n_episodes, animate, use_rl, rl_info, pairs_by_env, digests, seeds, settings)


def _start(
    folder: RunFolder, plan: _Plan, parallel: ParallelSettings, reuse: str | Path | None, out: Path
) -> dict[EpisodeKey, EpisodeResult]:
    """Start the run folder; the episodes already done (resumed, or reused once checked)."""
    reused = None
    if reuse is not None:
        reused = reusable_episodes(
            reuse, out, plan.pairs_by_env, plan.digests, bot_env.__version__, plan.seeds
        )
        checked = spot_check(
            reused,
            plan.pairs_by_env,
            lambda pairs, seed: run_evaluation(pairs, 1, seed, **asdict(parallel)).results,
        )
    done = folder.start(plan.settings)
    if reused is not None:
        taken = {k: r for k, r in reused.episodes.items() if k not in done}
        folder.record(list(taken.values()))  # the folder keeps every episode of its report
        folder.add_reuse_record(record_of(reused, len(taken), checked))
        done = {**taken, **done}
        print(
            f"--reuse: {len(taken)} episodes of {reused.source} copied into "
            f"{folder.episodes_file} ({len(checked)} re-run first: equal)"
        )
    return done


def _write_rows(
    config: ExperimentConfig,
    evaluation: Evaluation,
    rl_info: dict[str, dict[str, list[dict]]],
    out: Path,
) -> tuple[list[dict], list[dict]]:
    """Aggregate and write the episodes and summary rows; returns the rows and models' rows."""
    rows, model_rows, all_results, model_results = aggregate_results(
        config, evaluation.results, rl_info
    )
    write_results(all_results, rows, out)
    if model_results:
        (out / "episodes_rl_models.json").write_text(
            json.dumps([asdict(r) for r in model_results], indent=2)
        )
        (out / "summary_rl_models.json").write_text(json.dumps(model_rows, indent=2))
    return rows, model_rows


def _write_compare_report(
    config: ExperimentConfig,
    plan: _Plan,
    rows: list[dict],
    model_rows: list[dict],
    media: dict[str, dict[str, Any]],
    folder: RunFolder,
    out: Path,
    command: str,
    parallel: ParallelSettings,
    elapsed: float,
) -> Path:
    """Write ``summary.md`` and the report (Markdown and HTML); returns ``report.md``'s path."""
    agent_order = list(config.labels) + [a for a in config.rl_algos if plan.use_rl]
    by_env = {e: {r["agent"]: r for r in rows if r["env"] == e} for e in config.envs}
    n_pairs = sum(len(pairs) for pairs in plan.pairs_by_env.values())
    blocks: list[Block] = header_blocks(
        config,
        command,
        plan.n_episodes,
        parallel.workers,
        parallel.backend,
        elapsed,
        folder.reuse_records(),
        n_pairs,
        folder.sessions(),
    )
    summary = summary_blocks(config, by_env, agent_order)
    blocks += summary
    (out / "summary.md").write_text(to_markdown(summary))
    for env_id in config.envs:
        env_rows, specs = by_env[env_id], plan.rl_info[env_id]
        section = scenario_section(env_id, env_rows, model_rows, specs, media[env_id])
        blocks += scenario_blocks(config, section, agent_order, plan.n_episodes, out)
    blocks += compute_blocks(config, by_env, plan.rl_info, agent_order)
    blocks += [("h2", "Fairness"), ("p", fairness_text(config, plan.rl_info, plan.n_episodes))]
    return write_report(blocks, out, "bot_env comparison")


def _evaluate(
    config: ExperimentConfig,
    pairs_by_env: dict[str, list[tuple[str, Any]]],
    n_episodes: int,
    parallel: ParallelSettings,
    folder: RunFolder,
    done: dict[EpisodeKey, EpisodeResult],
) -> Evaluation:
    """Every (env, agent) on the common seeds into ``folder``, with the records drawn later."""
    m = config.media
    # the episode figures show the oracle dashed beside the drawn agent (when it is run)
    draws_oracle = ORACLE_AGENT in config.labels and m.agent != ORACLE_AGENT
    drawn = [m.agent] + ([ORACLE_AGENT] if draws_oracle else [])
    wanted = [(e, agent, m.seed) for e in config.envs for agent in drawn]
    evaluation = run_evaluation(
        pairs_by_env,
        n_episodes,
        config.seed,
        keep_records=wanted,
        done=done,
        on_results=folder.record,
        **asdict(parallel),
    )
    missing = [key for key in wanted if key not in evaluation.records]
    if missing:  # the media seed lies outside the evaluated seeds: run just those episodes
        specs = dict(zip(config.labels, config.agents, strict=True))
        for env_id, label, seed in missing:
            extra = run_evaluation(
                {env_id: [(label, specs[label])]},
                1,
                seed,
                keep_records=[(env_id, label, seed)],
                **asdict(replace(parallel, progress=False)),
            )
            evaluation.records.update(extra.records)
    return evaluation


def _draw_media(
    config: ExperimentConfig,
    evaluation: Evaluation,
    animate: bool,
    parallel: ParallelSettings,
    out: Path,
) -> dict[str, dict[str, Any]]:
    """The episode figure (and GIF) of each scenario, drawn in parallel from the records."""
    m = config.media
    jobs = []
    for env_id in config.envs:
        record: EpisodeRecord = evaluation.records[(env_id, m.agent, m.seed)]
        reference = evaluation.records.get((env_id, ORACLE_AGENT, m.seed))
        stem = media_stem(env_id, m.agent, m.seed)
        jobs.append((record, stem, animate, m.fps, m.every, m.colors, m.agent, reference))
    drawn = run_jobs(episode_media, jobs, desc="figures", **asdict(parallel))
    media = {}
    for env_id, d in zip(config.envs, drawn, strict=True):
        for name, data in d["files"].items():
            (out / name).write_bytes(data)
        stem = d["stem"]
        media[env_id] = {
            "png": f"{stem}.png",
            "gif": f"{stem}.gif" if f"{stem}.gif" in d["files"] else None,
            "gif_kb": len(d["files"].get(f"{stem}.gif", b"")) / 1024,
            "mean_cost": d["mean_cost"],
        }
    return media


def aggregate_results(
    config: ExperimentConfig,
    results: Sequence[EpisodeResult],
    rl_info: dict[str, dict[str, list[dict]]],
) -> tuple[list[dict], list[dict], list[EpisodeResult], list[EpisodeResult]]:
    """Summary rows (RL algorithms as the mean of their models) and per-model rows.

    Parameters
    ----------
    config : ExperimentConfig
        The experiment (envs, reference, ``also_against``).
    results : sequence of EpisodeResult
        Every episode of the run, the RL models one by one (``algo[seed]`` labels).
    rl_info : dict
        Per env, per RL algorithm, its models (:func:`agents.experiments.manifest.rl_specs`).

    Returns
    -------
    rows, model_rows, all_results, model_results
        The summary rows, the per-model rows, the episode results with the RL algorithms
        averaged, and the RL models' own results.
    """
    labels = {m["label"]: algo for e in rl_info for algo, ms in rl_info[e].items() for m in ms}
    model_results = [r for r in results if r.agent in labels]
    all_results = [r for r in results if r.agent not in labels]
    for e in config.envs:
        for algo, models in rl_info[e].items():
            env_results = [r for r in model_results if r.env_id == e]
            all_results += aggregate_models(env_results, algo, [m["label"] for m in models])
    rows = summarize(all_results, reference=config.reference, also_against=config.also_against)
    model_rows = summarize(
        model_results + [r for r in all_results if r.agent in (ORACLE_AGENT, *config.also_against)],
        reference=config.reference,
        also_against=config.also_against,
    )
    model_rows = [r for r in model_rows if r["agent"] in labels]
    for b in config.also_against:  # the models' family: the models alone
        adjust_p_values(model_rows, f"p_{b}", f"p_bh_{b}")
    for row in rows:
        trained = rl_info.get(row["env"], {}).get(row["agent"])
        if trained:
            row["model_spread"] = model_spread(
                [r for r in model_results if r.env_id == row["env"]], [m["label"] for m in trained]
            )
    return rows, model_rows, all_results, model_results


def scenario_section(
    env_id: str,
    env_rows: dict[str, dict],
    model_rows: list[dict],
    specs: dict[str, list[dict]],
    media: dict[str, Any],
) -> ScenarioSection:
    """What one scenario's report section draws: its rows, the RL models' rows and curves."""
    scenario = cached_env(env_id).unwrapped.scenario  # type: ignore[attr-defined]
    curves: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    trends: dict[str, list[TailTrend | None]] = {}
    for algo, models in specs.items():
        curves[algo], trends[algo] = [], []
        for m in models:
            if not Path(m["curve"]).exists():
                continue
            steps, cost = learning_curve(m["curve"], scenario.reward_scale, scenario.horizon_steps)
            curves[algo].append((steps, cost))
            try:  # the convergence criterion, as benchmarks/rl_budget.py reads it
                trends[algo].append(tail_trend(steps, cost, after=m.get("continued_from")))
            except ConfigError:  # too short a curve for a trend
                trends[algo].append(None)
    return ScenarioSection(env_id, scenario, env_rows, model_rows, specs, curves, media, trends)


def check_agents(env_id: str, specs: Sequence[Any]) -> None:
    """Build every agent once on ``env_id`` (bad names and unreadable models fail here)."""
    env = cached_env(env_id)
    for spec in specs:
        make_agent(spec, env)


def aggregate_models(
    results: Sequence[EpisodeResult], algo: str, labels: Sequence[str]
) -> list[EpisodeResult]:
    """One result per episode seed for ``algo``: the mean of its models' results."""
    by_seed: dict[int, list[EpisodeResult]] = {}
    for r in results:
        if r.agent in labels:
            by_seed.setdefault(r.seed, []).append(r)
    out = []
    for _, group in sorted(by_seed.items()):

        def mean(key: str, group=group) -> float:
            vals = [getattr(r, key) for r in group]
            return float(np.mean(vals)) if all(np.isfinite(vals)) else float("nan")

        out.append(
            replace(
                group[0],
                agent=algo,
                mean_cost=mean("mean_cost"),
                detection_fraction=mean("detection_fraction"),
                counter_detection_fraction=mean("counter_detection_fraction"),
                replaced_fraction=mean("replaced_fraction"),
                tma_rmse_m=mean("tma_rmse_m"),
                decision_p50_s=mean("decision_p50_s"),
                decision_p95_s=float(max(r.decision_p95_s for r in group)),
            )
        )
    return out


def learning_curve(
    path: str | Path, reward_scale: float, steps_per_episode: int
) -> tuple[np.ndarray, np.ndarray]:
    """Training steps and mean cost per step (dB) of a run's ``learning_curve.csv``.

    The CSV holds the mean evaluation return; a step's reward is ``-reward_scale * cost``.
    """
    data = np.atleast_1d(np.genfromtxt(path, delimiter=",", names=True))
    return data["timesteps"], -data["mean_reward"] / (reward_scale * steps_per_episode)


def model_spread(model_results: Sequence[EpisodeResult], labels: Sequence[str]) -> float:
    """Standard deviation over models of each model's mean cost (dB).

    Each model's costs are summed in seed order, so the spread does not depend on the order in
    which the episodes finished (2 workers and 1 give the same float).
    """
    ordered = sorted(model_results, key=lambda r: r.seed)
    means = [np.mean([r.mean_cost for r in ordered if r.agent == lab]) for lab in labels]
    return float(np.std(means, ddof=1)) if len(means) > 1 else float("nan")
