"""``bot eval``: agents on common seeds of one or more envs, with a small report."""

from __future__ import annotations

import argparse
import shlex
import time
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import bot_env
from agents.cli.common import SubParsers, add_out_arguments, add_parallel_arguments
from agents.registry import agent_names
from bot_env.registration import check_env_ids
from bot_env.validation import ConfigError, as_int, fail

if TYPE_CHECKING:
    from bot_env.record import EpisodeRecord

DEFAULT_EXPERIMENT = "paper"  # `bot eval` without --agent runs this experiment's agents


def add_parser(sub: SubParsers) -> None:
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
    p.add_argument(
        "--seed",
        type=int,
        default=None,
        help="episode i uses seed SEED + i (default: the `seed` of "
        f"configs/experiments/{DEFAULT_EXPERIMENT}.yaml, the comparison's evaluation range; "
        "seeds an RL model was trained or selected on are refused)",
    )
    p.add_argument(
        "--no-normalize",
        action="store_true",
        help="evaluate the ALGO:PATH models on raw observations, without their VecNormalize "
        "statistics (a model without them is refused otherwise)",
    )
    add_out_arguments(p, Path("out/eval"))
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_parallel_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Evaluate, print the table, write the results, one episode figure per env and a report."""
    from agents.experiments.evaluation import run_evaluation, write_results
    from agents.experiments.outputs import model_digests, open_run_folder
    from agents.experiments.parallel import default_workers
    from agents.experiments.statistics import format_table, summarize
    from agents.registry import REFERENCE_AGENT

    folder = open_run_folder(args.out, overwrite=args.overwrite, resume=args.resume)
    env_ids = check_env_ids(args.env or ["all"], "env")
    pairs, seed = _checked_agents(args, env_ids)
    drawn = REFERENCE_AGENT if REFERENCE_AGENT in dict(pairs) else pairs[0][0]
    done = folder.start(
        {
            "command": "bot eval",
            "version": bot_env.__version__,
            "envs": env_ids,
            "agents": pairs,
            "models": model_digests(spec for _, spec in pairs),
            "episodes": args.episodes,
            "seed": seed,
        }
    )
    t0 = time.perf_counter()
    evaluation = run_evaluation(
        {env_id: pairs for env_id in env_ids},
        args.episodes,
        seed,
        progress=not args.no_progress,
        workers=default_workers() if args.workers is None else args.workers,
        backend=args.backend,
        ray_address=args.ray_address,
        keep_records=[(env_id, drawn, seed) for env_id in env_ids],
        done=done,
        on_results=folder.record,
    )
    rows = summarize(evaluation.results)
    table = format_table(rows)
    print(table)
    out = args.out
    write_results(evaluation.results, rows, out)
    figures = _episode_figures(evaluation.records, env_ids, drawn, seed, out)
    elapsed = time.perf_counter() - t0
    _write_report(out, table, figures, env_ids, [label for label, _ in pairs], args, elapsed)
    print(f"wrote {out / 'report.md'} ({elapsed:.0f} s)")
    return 0


def _checked_agents(
    args: argparse.Namespace, env_ids: list[str]
) -> tuple[list[tuple[str, Any]], int]:
    """The ``(label, spec)`` pairs, checked on every env, and the first seed (set as args.seed)."""
    from agents.experiments.evaluation import cached_env
    from agents.experiments.experiment import load_experiment, no_duplicates
    from agents.registry import make_agent, parse_agent_spec

    experiment = load_experiment(DEFAULT_EXPERIMENT)
    seed = experiment.seed if args.seed is None else as_int(args.seed, "seed", ge=0)
    args.seed = seed  # the report's seed
    agents: list[Any] = args.agent or list(experiment.agents)
    as_int(args.episodes, "episodes", ge=1)
    if args.no_normalize:
        agents = _unnormalized(agents)
    pairs = [(parse_agent_spec(a).label, a) for a in agents]
    no_duplicates([label for label, _ in pairs], "agent")  # a repeat would double its rows
    # before any env is built: every model's scenario, spaces, statistics and seeds
    _check_models(pairs, env_ids, seed, args.episodes, experiment.seed)
    for env_id in env_ids:  # fail fast: bad names, unreadable models
        for _, spec in pairs:
            make_agent(spec, cached_env(env_id))
    return pairs, seed


def _episode_figures(
    records: Mapping[tuple[str, str, int], EpisodeRecord],
    env_ids: list[str],
    drawn: str,
    seed: int,
    out: Path,
) -> dict[str, str]:
    """The PNG of the drawn agent's first episode in each env; returns env id -> file name."""
    from agents.experiments.evaluation import cached_env
    from agents.experiments.media import media_stem
    from bot_env.render.episode import save_episode_png

    figures = {}
    for env_id in env_ids:
        name = f"{media_stem(env_id, drawn, seed)}.png"
        record = records[(env_id, drawn, seed)]
        world = cached_env(env_id).unwrapped.world  # type: ignore[attr-defined]
        save_episode_png(record, out / name, world, dpi=70, label=drawn)
        figures[env_id] = name
    return figures


def _unnormalized(agents: list[Any]) -> list[Any]:
    """``--no-normalize``: each ALGO:PATH model as ``{"name", "path", "normalize": False}``."""
    from agents.registry import parse_agent_spec

    parsed = [parse_agent_spec(a) for a in agents]
    if not any(p.is_rl for p in parsed):
        raise fail(
            "no-normalize", True, "only with an RL model among the agents (--agent ALGO:PATH)"
        )
    return [
        {"name": p.name, "path": p.path, "normalize": False} if p.is_rl else a
        for p, a in zip(parsed, agents, strict=True)
    ]


def _check_models(
    pairs: list[tuple[str, Any]], env_ids: list[str], seed: int, episodes: int, default: int
) -> None:
    """Each RL model fits each env (``check_model``) and its run's seeds avoid ``seed``'s range."""
    from agents.experiments.manifest import seed_overlaps, seed_ranges
    from agents.registry import parse_agent_spec
    from agents.rl.hyperparameters import EVAL_SEED_OFFSET
    from agents.rl.model_loading import check_model

    lo, hi = seed, seed + episodes - 1
    for label, spec in pairs:
        parsed = parse_agent_spec(spec)
        if not parsed.is_rl:
            continue
        assert parsed.path is not None
        for env_id in env_ids:
            normalize = parsed.options.get("normalize", True)
            record = check_model(parsed.name, parsed.path, env_id, normalize)
            if record is None:
                continue
            overlap = seed_overlaps(seed_ranges(record.seed, record.n_envs), lo, hi)
            if overlap:
                raise ConfigError(
                    f"seed: got {seed}; episodes use seeds {lo}..{hi}, which overlap {overlap}, "
                    f"the seeds {label} was trained or selected on (training seed "
                    f"{record.seed} with {record.n_envs} envs, evaluation env "
                    f"{EVAL_SEED_OFFSET} + seed; {record.source}); allowed: a --seed whose "
                    f"episodes avoid them, e.g. the default {default} (the comparison's "
                    "evaluation range)"
                )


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
        "same seeds (common random numbers), with a t-test p-value. Regret IQM [95% CI]: the "
        "interquartile mean of the per-episode regret (the mean of its middle 50%, robust to a "
        "few outlying episodes) with a 95% stratified-bootstrap interval (Agarwal et al., "
        "NeurIPS 2021). Detect % and counter-det %: over the controlled steps and the targets, "
        "the share of (step, target) pairs where the carrier detects the target, and where "
        "the target's sonar detects the carrier. The "
        "oracle is privileged (it knows the true future) and is only a bound.",
        "",
        table,
        "",
    ]
    for env_id, fname in figures.items():
        lines += [f"## {env_id}", "", f"![{env_id}]({fname})", ""]
    (out / "report.md").write_text("\n".join(lines))
