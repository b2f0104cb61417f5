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
with ``--reuse`` (``RUN/run.json``).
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
from agents.experiments.evaluation import EpisodeResult
from agents.experiments.experiment import ExperimentConfig, MediaConfig
from agents.experiments.manifest import rl_specs
from agents.experiments.media import media_stem
from agents.experiments.outputs import normal_json
from agents.experiments.report import to_markdown, write_report
from agents.experiments.report_sections import (
    compute_blocks,
    fairness_text,
    header_blocks,
    scenario_blocks,
    summary_blocks,
)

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


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("run", type=Path, help="the --out folder of a finished bot compare")
    parser.add_argument("--out", type=Path, required=True, help="where to write (not RUN)")
    parser.add_argument(
        "--models", default=None, help="the RL models' folder of the run (default: the run's)"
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
    media = {}
    for e in config.envs:
        stem = media_stem(e, m.agent, m.seed)
        gif = args.run / f"{stem}.gif"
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
