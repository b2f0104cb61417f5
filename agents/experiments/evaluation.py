"""Evaluation with common random numbers: episode ``i`` of every agent uses seed ``seed + i``.

The loop is the agent-env seam: an agent gets each step's observation and its *decision view*
(:func:`bot_env.envs.decision_view.decision_view`) and nothing else; the episode is scored
afterwards from the env's privileged record (docs/method.md).
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from agents.base import Agent, unwrap
from agents.experiments.parallel import run_jobs
from agents.registry import make_agent, parse_agent_spec
from bot_env.envs.decision_view import decision_view
from bot_env.record import EpisodeRecord
from bot_env.validation import as_int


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


def tma_rmse(record: EpisodeRecord) -> float:
    """Position RMSE (m) of the TMA over the controlled steps (NaN without TMA or a track).

    The root of the mean over steps of the mean over tracked targets of the squared error.
    """
    if record.tma_mean is None:
        return float("nan")
    sq_err = []
    for t in np.flatnonzero(record.controlled):
        m, w = record.tma_mean[t], record.targets[t]
        err2 = (m[:, 0] - w[:, 0]) ** 2 + (m[:, 2] - w[:, 2]) ** 2  # NaN: no track yet
        if np.isfinite(err2).any():
            sq_err.append(np.nanmean(err2))
    return float(math.sqrt(np.mean(sq_err))) if sq_err else float("nan")


def play_episode(
    env: gym.Env, agent: Agent, seed: int, env_id: str = "", progress: bool | None = False
) -> tuple[EpisodeResult, EpisodeRecord]:
    """Run one episode of ``agent`` from ``env.reset(seed=seed)``; its result and record.

    ``progress``: a tqdm bar over the steps (True; None: only on a terminal; False: none).
    """
    base = unwrap(env)
    obs, info = env.reset(seed=seed)
    agent.end_episode()
    n_dec, n_rep = len(agent.decision_times), len(agent.replan_times)
    replaced = []
    done = False
    bar = None
    if progress is not False:
        from tqdm.auto import tqdm

        bar = tqdm(
            total=int(base.scenario.horizon_steps),
            desc=f"episode of {agent.name}, seed {seed}",
            unit="step",
            disable=None if progress is None else False,
        )
    while not done:
        obs, _, term, trunc, info = env.step(agent.decide(obs, decision_view(info)))
        done = term or trunc
        replaced.append(bool(info["action_replaced"]))
        if bar is not None:
            bar.update()
    if bar is not None:
        bar.close()
    record = base.privileged().episode_record()
    controlled = record.controlled
    dec = np.array(agent.decision_times[n_dec:])
    rep = np.array(agent.replan_times[n_rep:])
    forecasts = getattr(agent, "forecasts", [])
    result = EpisodeResult(
        env_id=env_id or (env.spec.id if env.spec else base.scenario.name),
        agent=agent.name,
        seed=int(seed),
        steps=int(controlled.sum()),
        mean_cost=float(np.mean(record.cost[controlled])),
        detection_fraction=float(np.mean(record.detected[controlled].mean(axis=1))),
        counter_detection_fraction=float(np.mean(record.counter_detected[controlled].mean(axis=1))),
        tma_rmse_m=tma_rmse(record),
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
    return result, record


def run_episode(env: gym.Env, agent: Agent, seed: int, env_id: str = "") -> EpisodeResult:
    """Run one episode of ``agent`` from ``env.reset(seed=seed)`` and measure it."""
    return play_episode(env, agent, seed, env_id)[0]


_ENVS: dict[tuple[str, str], gym.Env] = {}


def cached_env(env_id: str, env_kwargs: dict[str, Any] | None = None) -> gym.Env:
    """One env per (id, overrides) and process: building the world loads its TL fields."""
    key = (env_id, json.dumps(env_kwargs or {}, sort_keys=True, default=str))
    if key not in _ENVS:
        _ENVS[key] = gym.make(env_id, **(env_kwargs or {}))
    return _ENVS[key]


@dataclass
class JobOutput:
    """What one evaluation job returns: its results, and the records it was asked to keep."""

    results: list[EpisodeResult]
    records: dict[int, EpisodeRecord] = field(default_factory=dict)


def run_episodes(
    env_id: str,
    agent: Any,
    seeds: Sequence[int],
    env_kwargs: dict[str, Any] | None = None,
    label: str | None = None,
    keep_records: Sequence[int] = (),
) -> JobOutput:
    """One agent on the given seeds (a job of :func:`run_evaluation`), with the kept records.

    The agent is built anew for each episode with its seed, so a result depends only on (env,
    agent, seed), not on how the seeds are split into jobs.
    """
    env = cached_env(env_id, env_kwargs)
    out = JobOutput([])
    for s in seeds:
        result, record = play_episode(env, make_agent(agent, env, s), s, env_id)
        if label is not None:
            result.agent = label
        out.results.append(result)
        if s in keep_records:
            out.records[s] = record
    return out


@dataclass
class Evaluation:
    """Results of :func:`run_evaluation`, and the records it kept: ``(env, label, seed)``."""

    results: list[EpisodeResult]
    records: dict[tuple[str, str, int], EpisodeRecord]


EpisodeKey = tuple[str, str, int]  # (env id, agent label, seed)


def _plan_jobs(
    pairs_by_env: Mapping[str, Sequence[tuple[str, Any]]],
    seeds: Sequence[int],
    chunk: int,
    env_kwargs: dict[str, Any] | None,
    done: Mapping[EpisodeKey, EpisodeResult],
    wanted: set[EpisodeKey],
) -> tuple[list[tuple[Any, ...]], list[tuple[str, str]]]:
    """The :func:`run_episodes` jobs (``chunk`` seeds each, not the ``done`` unless ``wanted``).

    Returns the jobs and each one's (env id, label).
    """
    jobs, keys = [], []
    for env_id, pairs in pairs_by_env.items():
        for label, spec in pairs:
            todo = [
                s for s in seeds if (env_id, label, s) not in done or (env_id, label, s) in wanted
            ]
            own = parse_agent_spec(spec).label
            for part in (todo[i : i + chunk] for i in range(0, len(todo), chunk)):
                keep = tuple(s for s in part if (env_id, label, s) in wanted)
                jobs.append((env_id, spec, part, env_kwargs, None if label == own else label, keep))
                keys.append((env_id, label))
    return jobs, keys


def _assemble(
    pairs_by_env: Mapping[str, Sequence[tuple[str, Any]]],
    seeds: Sequence[int],
    keys: Sequence[tuple[str, str]],
    parts: Sequence[JobOutput],
    done: Mapping[EpisodeKey, EpisodeResult],
) -> Evaluation:
    """The jobs' outputs and the known results as one :class:`Evaluation`, in order."""
    records, ran = {}, {}
    for (env_id, label), part in zip(keys, parts, strict=True):
        records.update({(env_id, label, s): rec for s, rec in part.records.items()})
        ran.update({(env_id, label, r.seed): r for r in part.results})
    known = {**ran, **done}  # a known result stays as it was (an episode re-run for its record)
    results = [
        known[(env_id, label, s)]
        for env_id, pairs in pairs_by_env.items()
        for label, _ in pairs
        for s in seeds
    ]
    return Evaluation(results, records)


def run_evaluation(
    pairs_by_env: Mapping[str, Sequence[tuple[str, Any]]],
    episodes: int,
    seed: int = 0,
    *,
    progress: bool = True,
    env_kwargs: dict[str, Any] | None = None,
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
    chunk: int = 1,
    keep_records: Sequence[tuple[str, str, int]] = (),
    done: Mapping[tuple[str, str, int], EpisodeResult] | None = None,
    on_results: Callable[[list[EpisodeResult]], None] | None = None,
) -> Evaluation:
    """Several envs' ``(label, spec)`` agents on the same seeds, as one list of jobs.

    Parameters
    ----------
    pairs_by_env : dict
        For each env id, the ``(label, agent spec)`` pairs to evaluate.
    episodes, seed : int
        Episode ``i`` uses env and agent seed ``seed + i``.
    workers, backend, ray_address
        As in :func:`agents.experiments.parallel.run_jobs` (only the times depend on them).
    chunk : int
        Episodes per job (default 1: ``on_results`` hears of each episode as it finishes).
    keep_records : sequence of (env id, label, seed)
        Episodes whose records to return.
    done : dict, optional
        Known results by ``(env id, label, seed)`` (resumed): not run unless in ``keep_records``.
    on_results : callable, optional
        Called in this process with each job's new results as it finishes.

    Returns
    -------
    Evaluation
        Results ordered by env, agent, then seed.
    """
    episodes = as_int(episodes, "episodes", ge=1)
    chunk = as_int(chunk, "chunk", ge=1)
    done = dict(done or {})
    seeds = [seed + i for i in range(episodes)]
    jobs, keys = _plan_jobs(pairs_by_env, seeds, chunk, env_kwargs, done, set(keep_records))

    def finished(i: int, part: JobOutput) -> None:
        new = [r for r in part.results if (*keys[i], r.seed) not in done]
        if on_results is not None and new:
            on_results(new)

    parts = run_jobs(
        run_episodes,
        jobs,
        workers=workers,
        backend=backend,
        ray_address=ray_address,
        progress=progress,
        desc=" ".join(e.split("/")[-1] for e in pairs_by_env),
        on_result=finished,
    )
    return _assemble(pairs_by_env, seeds, keys, parts, done)


def evaluate(
    env_id: str,
    agent_names: Sequence[Any],
    episodes: int,
    seed: int = 0,
    progress: bool = True,
    env_kwargs: dict[str, Any] | None = None,
    *,
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
    chunk: int = 1,
) -> list[EpisodeResult]:
    """Every agent on the same ``episodes`` seeds ``seed .. seed + episodes - 1``.

    Parameters
    ----------
    env_id : str
        A registered env id.
    agent_names : sequence of agent specs or (label, spec) pairs
        Specs for :func:`agents.registry.make_agent`; a pair reports ``spec`` under ``label``.
    episodes, seed : int
        Episode ``i`` uses env and agent seed ``seed + i``.
    workers, backend, ray_address, chunk
        As in :func:`run_evaluation`.

    Returns
    -------
    list of EpisodeResult
        Ordered by agent, then seed.
    """
    pairs = [
        (str(a[0]), a[1]) if isinstance(a, tuple) else (parse_agent_spec(a).label, a)
        for a in agent_names
    ]
    env = cached_env(env_id, env_kwargs)
    for _, spec in pairs:
        make_agent(spec, env)  # fail fast on a bad name or model
    return run_evaluation(
        {env_id: pairs},
        episodes,
        seed,
        progress=progress,
        env_kwargs=env_kwargs,
        workers=workers,
        backend=backend,
        ray_address=ray_address,
        chunk=chunk,
    ).results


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
