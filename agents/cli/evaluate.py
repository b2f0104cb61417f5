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
    from agents.rl.run_records import RunRecord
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
        "--env",
        action="append",
        help="env id (repeatable; 'all': the paper's four scenarios, bot_env/Scenario1-v0 .. "
        "Scenario4-v0; bot_env/Scenario5-v0 by its id; default: all)",
    )
    p.add_argument(
        "--agent",
        action="append",
        metavar="AGENT",
        help=f"repeatable: one of {agent_names()}, or ALGO:PATH of a trained model "
        "(ALGO: ppo, dqn, ..., or rl-zoo3's ppo_lstm, ppo_mask; default: the agents of "
        "configs/experiments/paper.yaml)",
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
    p.add_argument(
        "--env-kwargs",
        nargs="+",
        metavar="KEY:VALUE",
        default=None,
        help="scenario overrides of every env, as bot train's --env-kwargs (and rl-zoo3's "
        "enjoy), e.g. horizon_steps:20 (default: those the ALGO:PATH models were trained "
        "with, from their run records; a model trained with others is refused)",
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
    given = _given_env_kwargs(args.env_kwargs, env_ids)
    pairs, seed, env_kwargs = _checked_agents(args, env_ids, given)
    drawn = REFERENCE_AGENT if REFERENCE_AGENT in dict(pairs) else pairs[0][0]
    settings: dict[str, Any] = {
        "command": "bot eval",
        "version": bot_env.__version__,
        "envs": env_ids,
        "agents": pairs,
        "models": model_digests(spec for _, spec in pairs),
        "episodes": args.episodes,
        "seed": seed,
    }
    if env_kwargs:  # (absent, as before, without: a resumed older run folder still matches)
        settings["env_kwargs"] = env_kwargs
    done = folder.start(settings)
    t0 = time.perf_counter()
    evaluation = run_evaluation(
        {env_id: pairs for env_id in env_ids},
        args.episodes,
        seed,
        progress=not args.no_progress,
        env_kwargs=env_kwargs or None,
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
    figures = _episode_figures(evaluation.records, env_ids, drawn, seed, out, env_kwargs)
    elapsed = time.perf_counter() - t0
    labels = [label for label, _ in pairs]
    _write_report(out, table, figures, env_ids, labels, args, elapsed, env_kwargs)
    print(f"wrote {out / 'report.md'} ({elapsed:.0f} s)")
    return 0


def _given_env_kwargs(items: list[str] | None, env_ids: list[str]) -> dict[str, Any] | None:
    """``--env-kwargs``, parsed and checked against every env's scenario (None: not given)."""
    if items is None:
        return None
    from agents.rl.training_envs import check_env_kwargs
    from agents.rl.zoo import parse_pairs

    given = parse_pairs(items, "--env-kwargs")
    for env_id in env_ids:
        try:
            check_env_kwargs(env_id, given)
        except ConfigError as err:
            raise ConfigError(f"--env-kwargs: {err}") from None
    return given


def _checked_agents(
    args: argparse.Namespace, env_ids: list[str], given: dict[str, Any] | None
) -> tuple[list[tuple[str, Any]], int, dict[str, Any]]:
    """The checked agents, the first seed and the env kwargs of the evaluation.

    The ``(label, spec)`` pairs, checked on every env; the first seed (set as args.seed); the
    env kwargs of every env (:func:`_evaluation_env_kwargs`).
    """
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
    records = _check_models(pairs, env_ids, seed, args.episodes, experiment.seed)
    env_kwargs = _evaluation_env_kwargs(given, records)
    for env_id in env_ids:  # fail fast: bad names, unreadable models
        for _, spec in pairs:
            make_agent(spec, cached_env(env_id, env_kwargs or None))
    return pairs, seed, env_kwargs


def _evaluation_env_kwargs(
    given: dict[str, Any] | None, records: list[tuple[str, RunRecord]]
) -> dict[str, Any]:
    """The env kwargs every env of the evaluation is made with.

    ``--env-kwargs`` if given, else those the RL models were trained with (their run
    records'; the scenario's own where they have none). Either way each model must have been
    trained on the scenario they make (:func:`~agents.rl.trained_env.scenario_differences`):
    a mismatch is one line. Says in one line when the models' env kwargs are applied.
    """
    from agents.rl.trained_env import (
        describe,
        format_kwargs,
        scenario_differences,
        scenario_overrides,
        trained_scenario_name,
    )

    if given is not None:
        kwargs, origin = dict(given), "--env-kwargs"
    elif records:
        label, first = records[0]
        kwargs = scenario_overrides(first.env_kwargs)
        origin = f"the run record of {label} ({first.source})"
    else:
        return {}
    for label, record in records:
        name = trained_scenario_name(record)
        diff = [] if name is None else scenario_differences(name, record.env_kwargs, kwargs)
        if not diff:
            continue
        trained = format_kwargs(scenario_overrides(record.env_kwargs))
        where = f"{label} was trained with env kwargs {trained} (run record {record.source})"
        if given is not None:
            raise ConfigError(
                f"--env-kwargs: got {format_kwargs(given)}, but {where}: "
                f"{describe(diff, 'trained', '--env-kwargs')}; allowed: the env kwargs it was "
                "trained with, or no --env-kwargs (bot eval then applies its run's)"
            )
        raise ConfigError(
            f"agent: {where}, but {origin} sets {format_kwargs(kwargs)}: "
            f"{describe(diff, label, 'the other')}; allowed: models trained on the same "
            "scenario in one bot eval (evaluate the others in a run of their own)"
        )
    if given is None and kwargs:
        print(f"env kwargs of every env: {format_kwargs(kwargs)}, from {origin}")
    return kwargs


def _episode_figures(
    records: Mapping[tuple[str, str, int], EpisodeRecord],
    env_ids: list[str],
    drawn: str,
    seed: int,
    out: Path,
    env_kwargs: dict[str, Any],
) -> dict[str, str]:
    """The PNG of the drawn agent's first episode in each env; returns env id -> file name."""
    from agents.experiments.evaluation import cached_env
    from agents.experiments.media import media_stem
    from bot_env.render.episode import save_episode_png

    figures = {}
    for env_id in env_ids:
        name = f"{media_stem(env_id, drawn, seed)}.png"
        record = records[(env_id, drawn, seed)]
        world = cached_env(env_id, env_kwargs or None).unwrapped.world  # type: ignore[attr-defined]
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
) -> list[tuple[str, RunRecord]]:
    """Each RL model fits each env (``check_model``) and its run's seeds avoid ``seed``'s range.

    Returns the ``(label, run record)`` of each model that has one.
    """
    from agents.experiments.manifest import seed_overlaps, seed_ranges
    from agents.registry import parse_agent_spec
    from agents.rl.hyperparameters import EVAL_SEED_OFFSET
    from agents.rl.model_loading import check_model

    lo, hi = seed, seed + episodes - 1
    records: list[tuple[str, RunRecord]] = []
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
            if (label, record) not in records:
                records.append((label, record))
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
    return records


def _write_report(out, table, figures, env_ids, labels, args, elapsed, env_kwargs) -> None:
    from agents.rl.trained_env import format_kwargs

    kwargs = f"; env kwargs: {format_kwargs(env_kwargs)}" if env_kwargs else ""
    lines = [
        "# bot_env evaluation",
        "",
        f"Command: `bot {shlex.join(args.argv)}` "
        f"(envs: {', '.join(env_ids)}; agents: {', '.join(labels)}; {args.episodes} episodes "
        f"from seed {args.seed}{kwargs}); {elapsed:.0f} s.",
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
