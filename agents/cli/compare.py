"""``bot compare`` (and ``bot demo``): every agent on every scenario, into a report."""

from __future__ import annotations

import argparse
import dataclasses
import shlex
from pathlib import Path
from typing import TYPE_CHECKING

from agents.cli.common import SubParsers, add_out_arguments, add_parallel_arguments
from bot_env.registration import check_env_ids
from bot_env.validation import fail

if TYPE_CHECKING:
    from agents.experiments.experiment import ExperimentConfig


def add_parser(sub: SubParsers) -> None:
    """Register ``bot compare`` and ``bot demo`` (= ``bot compare --quick``)."""
    help_ = "all agents (classical, planner, RL, oracle) on all scenarios, with a report"
    for name, quick in (("compare", False), ("demo", True)):
        p = sub.add_parser(
            name,
            help=help_ if name == "compare" else "the main job: `bot compare --quick`",
            description="Run an experiment (configs/experiments/*.yaml): every agent and the "
            "committed RL models on common seeds of every scenario; write report.md/.html "
            "with tables (mean cost, regret, paired tests, detection, TMA error, compute), "
            "bar charts, learning curves, episode figures and animations.",
        )
        p.add_argument(
            "--config", default="paper", help="experiment YAML or shipped name (default: paper)"
        )
        add_out_arguments(p, Path(f"out/{name}"))
        if quick:  # bot demo is always quick
            p.set_defaults(quick=True)
        else:
            p.add_argument(
                "--quick",
                action="store_true",
                help="the experiment's quick_episodes instead of its episodes",
            )
        p.add_argument("--episodes", type=int, default=None, help="override the episode count")
        p.add_argument("--env", action="append", help="only these env ids (repeatable)")
        p.add_argument("--models", type=Path, default=None, help="override rl.models")
        p.add_argument("--no-rl", action="store_true", help="leave the RL policies out")
        p.add_argument("--no-animations", action="store_true", help="no GIFs")
        p.add_argument(
            "--reuse",
            type=Path,
            default=None,
            metavar="DIR",
            help="take the episodes of every (scenario, agent) that the earlier run folder "
            "DIR ran with the same spec under the same label, the same model file and "
            "bot_env version, instead of running them (e.g. after retraining one RL "
            "algorithm); the first of each is run again and must come out the same",
        )
        p.add_argument("--no-progress", action="store_true")
        add_parallel_arguments(p)
        p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the experiment and print its summary table."""
    from agents.experiments.compare import run_compare
    from agents.experiments.experiment import load_experiment

    config = load_experiment(args.config)
    if args.env:
        config = dataclasses.replace(config, envs=tuple(check_env_ids(args.env, "env")))
    if args.models is not None:
        if args.no_rl:
            raise fail("models", str(args.models), "no --models with --no-rl (it would be unused)")
        if not config.rl_algos:
            raise fail(
                "models",
                str(args.models),
                f"--models only with an experiment that evaluates RL models; {args.config} has "
                "no `rl` section (rl.algos): add one, or leave --models out",
            )
        config = dataclasses.replace(config, rl_models=args.models)
    if not args.no_rl:
        _check_trained_scenarios(config)
    result = run_compare(
        config,
        args.out,
        quick=args.quick,
        episodes=args.episodes,
        workers=args.workers,
        backend=args.backend,
        ray_address=args.ray_address,
        use_rl=not args.no_rl,
        animations=False if args.no_animations else None,
        progress=not args.no_progress,
        command="bot " + shlex.join(args.argv),
        overwrite=args.overwrite,
        resume=args.resume,
        reuse=args.reuse,
    )
    summary = args.out / "summary.md"
    print(summary.read_text() if summary.exists() else "")
    print(f"wrote {result['report']} and report.html ({result['elapsed_s']:.0f} s)")
    return 0


def _check_trained_scenarios(config: ExperimentConfig) -> None:
    """Every RL model of the experiment was trained on the scenario it is compared on.

    A comparison evaluates every agent on each scenario as it is: a model whose run record
    says it was trained with other env kwargs (``bot train --env-kwargs horizon_steps:20``) is
    refused in one line, before any env is built (:mod:`agents.rl.trained_env`).
    """
    from agents.experiments.manifest import rl_specs
    from agents.rl.run_records import model_run_record
    from agents.rl.trained_env import check_trained_scenario

    if not config.rl_algos or config.rl_models is None:
        return
    for env_id in config.envs:
        for models in rl_specs(config.rl_models, config.rl_algos, env_id).values():
            for m in models:
                path = Path(str(m["spec"]).split(":", 1)[1])
                check_trained_scenario(
                    model_run_record(path),
                    f"{m['label']} ({path})",
                    None,
                    "rl.models",
                    "models trained on the scenarios as they are (a comparison evaluates every "
                    "agent on each scenario's own episodes; bot eval applies a run's env kwargs)",
                )
