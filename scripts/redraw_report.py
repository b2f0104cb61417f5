"""Recompute a `bot compare` report from its run folder's episodes, without running any episode.

    python scripts/redraw_report.py out/compare_full --out /tmp/redrawn [--models models]
    cd /tmp/redrawn && cp report.md report.html summary.json summary.md summary_rl_models.json DEST

When the statistics or the report's layout change (a new column) and the episodes did not,
this rebuilds the summaries and the report from ``RUN/episodes.jsonl`` (every episode, the RL
models one by one) with this checkout's code: the summary rows
(:func:`agents.experiments.statistics.summarize`), ``summary.json``, ``summary.md``,
``summary_rl_models.json``, the report (Markdown and HTML) and its regret and learning-curve
charts, written into ``--out``. Unlike ``bot compare --resume`` it runs no episode: the episode
figures and animations are not redrawn (the report names ``RUN``'s, and its GIF sizes are read
there). The header keeps the run's command, workers, backend and wall time (read from
``RUN/report.md``) and the account of the episodes it took with ``--reuse`` (``RUN/run.json``).
The experiment is ``configs/experiments/paper.yaml`` with ``--models``; its envs, agents,
reference and seeds must be the run's (checked against ``RUN/run.json``).
"""

from __future__ import annotations

import argparse
import json
import re
from dataclasses import fields, replace
from pathlib import Path

from agents.experiments import compare
from agents.experiments.evaluation import EpisodeResult
from agents.experiments.experiment import load_experiment
from agents.experiments.manifest import rl_specs
from agents.experiments.media import media_stem
from agents.experiments.report import to_markdown, write_report
from agents.experiments.report_sections import (
    compute_blocks,
    fairness_text,
    header_blocks,
    scenario_blocks,
    summary_blocks,
)

HEADER = re.compile(r"Command: `([^`]*)`.*?; (\d+) worker\(s\), backend (\w+); (\d+) s on")


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("run", type=Path, help="the --out folder of a finished bot compare")
    parser.add_argument("--out", type=Path, required=True, help="where to write (not RUN)")
    parser.add_argument("--models", default="models", help="the RL models' folder of the run")
    args = parser.parse_args()
    if args.out.resolve() == args.run.resolve():
        raise SystemExit(f"out: got {args.out}, the run folder; allowed: another folder")
    run_record = json.loads((args.run / "run.json").read_text())
    settings = run_record["settings"]
    match = HEADER.search((args.run / "report.md").read_text())
    if match is None:
        raise SystemExit(f"run: {args.run / 'report.md'} has no Command/worker(s) header line")
    command, workers, backend, elapsed = match[1], int(match[2]), match[3], float(match[4])
    config = replace(load_experiment("paper"), rl_models=args.models)
    for key in ("envs", "labels", "reference", "rl_algos", "seed"):
        value = getattr(config, key)
        value = list(value) if isinstance(value, tuple | list) else value
        if value != settings["experiment"][key]:
            raise SystemExit(f"{key}: the run has {settings['experiment'][key]}, paper {value}")
    names = {f.name for f in fields(EpisodeResult)}
    results = []
    for i, line in enumerate((args.run / "episodes.jsonl").read_text().splitlines(), 1):
        d = json.loads(line)
        if set(d) != names:
            raise SystemExit(f"episodes.jsonl line {i}: fields {sorted(set(d) ^ names)} differ")
        results.append(EpisodeResult(**d))
    n_episodes = settings["episodes"]
    rl_info = {e: rl_specs(Path(args.models), config.rl_algos, e) for e in config.envs}
    rows, model_rows, _, _ = compare.aggregate_results(config, results, rl_info)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(rows, indent=2))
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
    agent_order = list(config.labels) + list(config.rl_algos)
    by_env = {e: {r["agent"]: r for r in rows if r["env"] == e} for e in config.envs}
    n_pairs = sum(len(config.labels) + sum(map(len, rl_info[e].values())) for e in config.envs)
    reused = run_record.get("reused", [])
    blocks = header_blocks(config, command, n_episodes, workers, backend, elapsed, reused, n_pairs)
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
