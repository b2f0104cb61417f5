"""Recompute a `bot compare` report from its run folder's episodes, without running any episode.

    python scripts/redraw_report.py out/compare_full --out /tmp/redrawn [--models models]
    cd /tmp/redrawn && cp report.md report.html summary.json summary.md summary_rl_models.json DEST

When the statistics or the report's layout change (a new column) and the episodes did not,
this rebuilds the summaries and the report from ``RUN/episodes.jsonl`` (every episode, the RL
models one by one) with this checkout's code: the summary rows
(:func:`agents.experiments.statistics.summarize`), ``summary.json``, ``summary.md``,
``summary_rl_models.json`` (a run with RL models), the report (Markdown and HTML) and its regret
and learning-curve charts, written into ``--out``. Unlike ``bot compare --resume`` it runs no
episode: the episode figures and animations are not redrawn (the report names ``RUN``'s, and
its GIF sizes are read there). The header keeps the run's command, experiment file, workers,
backend and wall time (read from ``RUN/report.md``) and the account of the episodes it took
with ``--reuse`` (``RUN/run.json``). With ``--media`` the episode figures and animations are
redrawn too, with this checkout's drawing code: the drawn episodes (the media agent's and the
oracle's at the media seed, in each scenario) are played again, and each must give the run's
result for that episode (its mean cost and step count, to the bit) before it is drawn, so the
figures show the run's episodes.
The experiment is the run's, as ``RUN/run.json`` records it (its envs after ``--env``, agents,
reference, seeds, media; RL models unless it ran with ``--no-rl``), with the RL models of
``--models`` (default: the run's folder), which must be the run's models. With the code of the
run, the files it writes are the run's byte for byte (tests/scripts/test_redraw_report.py).
"""

from __future__ import annotations

import argparse
import json
import re
from dataclasses import asdict, fields
from pathlib import Path

from agents.experiments import compare
from agents.experiments.evaluation import EpisodeResult, cached_env, play_episode
from agents.experiments.experiment import ExperimentConfig, MediaConfig
from agents.experiments.manifest import rl_specs
from agents.experiments.media import episode_media, media_stem
from agents.experiments.outputs import normal_json
from agents.experiments.report import to_markdown, write_report
from agents.experiments.report_sections import (
    compute_blocks,
    fairness_text,
    header_blocks,
    scenario_blocks,
    summary_blocks,
)
from agents.registry import ORACLE_AGENT, make_agent

# the header line; a run of before sessions were recorded gives its wall time there ("N s on")
HEADER = re.compile(
    r"Command: `([^`]*)` \(experiment `([^`]*)`\).*?; (\d+) worker\(s\), backend (\w+); "
    r"(?:(\d+) s on)?"
)


def run_config(experiment: dict, source: str, models: str | None) -> ExperimentConfig:
    """The run's experiment from ``run.json``'s ``settings.experiment`` (``models``: override)."""
    rl_models = models if models is not None else experiment["rl_models"]
    return ExperimentConfig(
        envs=tuple(experiment["envs"]),
        agents=tuple(experiment["agents"]),
        labels=tuple(experiment["labels"]),
        rl_models=None if rl_models is None else Path(rl_models),
        rl_algos=tuple(experiment["rl_algos"]),
        seed=int(experiment["seed"]),
        episodes=int(experiment["episodes"]),
        quick_episodes=int(experiment["quick_episodes"]),
        reference=experiment["reference"],
        media=MediaConfig(**experiment["media"]),
        source=source,
        also_against=tuple(experiment.get("also_against", ())),
    )


def redraw_media(config: ExperimentConfig, results: list[EpisodeResult], out: Path) -> None:
    """Play the run's drawn episodes again, check them against the run, draw them into ``out``.

    Raises SystemExit if a replayed episode's mean cost or step count is not the run's.
    """
    m = config.media
    specs = dict(zip(config.labels, config.agents, strict=True))
    drawn = [m.agent] + (
        [ORACLE_AGENT] if ORACLE_AGENT in specs and m.agent != ORACLE_AGENT else []
    )
    run = {(r.env_id, r.agent, r.seed): r for r in results}
    for e in config.envs:
        records = {}
        for label in drawn:
            env = cached_env(e)
            result, record = play_episode(env, make_agent(specs[label], env, m.seed), m.seed, e)
            before = run.get((e, label, m.seed))
            if before is None or (result.mean_cost, result.steps) != (
                before.mean_cost,
                before.steps,
            ):
                raise SystemExit(
                    f"media: {e} {label} seed {m.seed} replayed to mean cost {result.mean_cost!r} "
                    f"in {result.steps} steps; the run has "
                    f"{None if before is None else (before.mean_cost, before.steps)}"
                )
            records[label] = record
        stem = media_stem(e, m.agent, m.seed)
        d = episode_media(
            records[m.agent],
            stem,
            m.animations,
            m.fps,
            m.every,
            m.colors,
            m.agent,
            records.get(ORACLE_AGENT),
        )
        for name, data in d["files"].items():
            (out / name).write_bytes(data)
        print(f"redrew {', '.join(sorted(d['files']))} ({e}: the run's episode, replayed equal)")


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("run", type=Path, help="the --out folder of a finished bot compare")
    parser.add_argument("--out", type=Path, required=True, help="where to write (not RUN)")
    parser.add_argument(
        "--models", default=None, help="the RL models' folder of the run (default: the run's)"
    )
    parser.add_argument(
        "--media",
        action="store_true",
        help="also redraw the episode figures and animations (replays the drawn episodes)",
    )
    args = parser.parse_args()
    if args.out.resolve() == args.run.resolve():
        raise SystemExit(f"out: got {args.out}, the run folder; allowed: another folder")
    run_record = json.loads((args.run / "run.json").read_text())
    settings = run_record["settings"]
    match = HEADER.search((args.run / "report.md").read_text())
    if match is None:
        raise SystemExit(f"run: {args.run / 'report.md'} has no Command/worker(s) header line")
    command, source, workers, backend = match[1], match[2], int(match[3]), match[4]
    elapsed = float(match[5] or 0.0)
    config = run_config(settings["experiment"], source, None)
    rebuilt = normal_json({k: v for k, v in asdict(config).items() if k != "source"})
    if rebuilt != settings["experiment"]:
        raise SystemExit(f"run: {args.run / 'run.json'} holds an experiment of other fields")
    config = run_config(settings["experiment"], source, args.models)
    run_labels = {e: [label for label, _ in pairs] for e, pairs in settings["agents"].items()}
    use_rl = bool(config.rl_algos) and config.rl_models is not None
    use_rl = use_rl and any(len(labels) > len(config.labels) for labels in run_labels.values())
    names = {f.name for f in fields(EpisodeResult)}
    results = []
    for i, line in enumerate((args.run / "episodes.jsonl").read_text().splitlines(), 1):
        d = json.loads(line)
        if set(d) != names:
            raise SystemExit(f"episodes.jsonl line {i}: fields {sorted(set(d) ^ names)} differ")
        results.append(EpisodeResult(**d))
    n_episodes = settings["episodes"]
    rl_info = {
        e: rl_specs(config.rl_models, config.rl_algos, e) if use_rl else {}  # type: ignore[arg-type]
        for e in config.envs
    }
    for e in config.envs:  # the models' labels (algorithm and training seed) are the run's
        labels = list(config.labels) + [m["label"] for ms in rl_info[e].values() for m in ms]
        if labels != run_labels[e]:
            raise SystemExit(
                f"models: {e} has the agents {run_labels[e]} in the run, {labels} here"
            )
    rows, model_rows, _, _ = compare.aggregate_results(config, results, rl_info)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(rows, indent=2))
    if model_rows:
        (out / "summary_rl_models.json").write_text(json.dumps(model_rows, indent=2))
    m = config.media
    media_dir = args.run
    if args.media:
        redraw_media(config, results, out)
        media_dir = out
    media = {}
    for e in config.envs:
        stem = media_stem(e, m.agent, m.seed)
        gif = media_dir / f"{stem}.gif"
        drawn = next(r for r in results if (r.env_id, r.agent, r.seed) == (e, m.agent, m.seed))
        media[e] = {
            "png": f"{stem}.png",
            "gif": gif.name if gif.exists() else None,
            "gif_kb": gif.stat().st_size / 1024 if gif.exists() else 0.0,
            "mean_cost": drawn.mean_cost,
        }
    agent_order = list(config.labels) + (list(config.rl_algos) if use_rl else [])
    by_env = {e: {r["agent"]: r for r in rows if r["env"] == e} for e in config.envs}
    n_pairs = sum(len(labels) for labels in run_labels.values())
    reused = run_record.get("reused", [])
    sessions = run_record.get("sessions")  # None: the header's own wall time (elapsed)
    blocks = header_blocks(
        config, command, n_episodes, workers, backend, elapsed, reused, n_pairs, sessions
    )
    summary = summary_blocks(config, by_env, agent_order)
    blocks += summary
    (out / "summary.md").write_text(to_markdown(summary))
    for e in config.envs:
        section = compare.scenario_section(e, by_env[e], model_rows, rl_info[e], media[e])
        blocks += scenario_blocks(config, section, agent_order, n_episodes, out)
    blocks += compute_blocks(config, by_env, rl_info, agent_order)
    blocks += [("h2", "Fairness"), ("p", fairness_text(config, rl_info, n_episodes))]
    print(f"wrote {write_report(blocks, out, 'bot_env comparison')} from {len(results)} episodes")


if __name__ == "__main__":
    main()
