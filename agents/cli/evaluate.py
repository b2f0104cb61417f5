"""``bot eval``: agents on common seeds of one or more envs, with a small report."""

from __future__ import annotations

import argparse
import shlex
import time
from pathlib import Path

from agents.cli.common import add_parallel_arguments
from agents.registry import agent_names
from bot_env.registration import check_env_ids
from bot_env.validation import as_int

DEFAULT_EXPERIMENT = "paper"  # `bot eval` without --agent runs this experiment's agents


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``bot eval``."""
    p = sub.add_parser(
        "eval",
        help="evaluate agents on common seeds",
        description="Run each agent on the same seeds of each env (common random numbers) and "
        "report mean cost with 95% CI, regret against the oracle, paired differences against "
        "the planner, detection and counter-detection, TMA error and compute.",
    )
    p.add_argument(
        "--env", action="append", help="env id (repeatable; 'all' for the four; default: all)"
    )
    p.add_argument(
        "--agent",
        action="append",
        metavar="AGENT",
        help=f"repeatable: one of {agent_names()}, or ALGO:PATH of a trained model "
        "(default: the agents of configs/experiments/paper.yaml)",
    )
    p.add_argument(
        "--episodes", type=int, default=20, help="episodes per agent and env (default: 20)"
    )
    p.add_argument("--seed", type=int, default=0, help="episode i uses seed SEED + i (default: 0)")
    p.add_argument(
        "--out", type=Path, default=Path("out/eval"), help="output folder (default: out/eval)"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_parallel_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Evaluate, print the table, write the results, one episode figure per env and a report."""
    from agents.experiments.evaluation import cached_env, run_evaluation, write_results
    from agents.experiments.experiment import load_experiment, no_duplicates
    from agents.experiments.media import media_stem
    from agents.experiments.parallel import default_workers
    from agents.experiments.statistics import format_table, summarize
    from agents.registry import REFERENCE_AGENT, make_agent, parse_agent_spec
    from bot_env.render.episode import save_episode_png

    env_ids = check_env_ids(args.env or ["all"], "env")
    agents = args.agent or list(load_experiment(DEFAULT_EXPERIMENT).agents)
    as_int(args.episodes, "episodes", ge=1)
    pairs = [(parse_agent_spec(a).label, a) for a in agents]
    no_duplicates([label for label, _ in pairs], "agent")  # a repeat would double its rows
    for env_id in env_ids:  # fail fast: bad names, unreadable models
        for _, spec in pairs:
            make_agent(spec, cached_env(env_id))
    drawn = REFERENCE_AGENT if REFERENCE_AGENT in dict(pairs) else pairs[0][0]
    t0 = time.perf_counter()
    evaluation = run_evaluation(
        {env_id: pairs for env_id in env_ids},
        args.episodes,
        args.seed,
        progress=not args.no_progress,
        workers=default_workers() if args.workers is None else args.workers,
        backend=args.backend,
        ray_address=args.ray_address,
        keep_records=[(env_id, drawn, args.seed) for env_id in env_ids],
    )
    rows = summarize(evaluation.results)
    table = format_table(rows)
    print(table)
    out = args.out
    write_results(evaluation.results, rows, out)
    figures = {}
    for env_id in env_ids:
        name = f"{media_stem(env_id, drawn, args.seed)}.png"
        record = evaluation.records[(env_id, drawn, args.seed)]
        world = cached_env(env_id).unwrapped.world  # type: ignore[attr-defined]
        save_episode_png(record, out / name, world, dpi=70)
        figures[env_id] = name
    elapsed = time.perf_counter() - t0
    _write_report(out, table, figures, env_ids, [label for label, _ in pairs], args, elapsed)
    print(f"wrote {out / 'report.md'} ({elapsed:.0f} s)")
    return 0


def _write_report(out, table, figures, env_ids, labels, args, elapsed) -> None:
    lines = [
        "# bot_env evaluation",
        "",
        f"Command: `bot {shlex.join(args.argv)}` "
        f"(envs: {', '.join(env_ids)}; agents: {', '.join(labels)}; {args.episodes} episodes "
        f"from seed {args.seed}); {elapsed:.0f} s.",
        "",
        "Mean stage cost in dB over the controlled steps (lower is better), mean ± 95% CI over "
        "episodes; regret and the difference against the planner (`mdp`) are paired over the "
        "same seeds (common random numbers), with a t-test p-value. The oracle is privileged "
        "(it knows the true future) and is only a bound.",
        "",
        table,
        "",
    ]
    for env_id, fname in figures.items():
        lines += [f"## {env_id}", "", f"![{env_id}]({fname})", ""]
    (out / "report.md").write_text("\n".join(lines))
