"""The ``bot`` command line.

Subcommands:

``bot field``
    Compute (or load from cache) a PyRAM transmission-loss field and draw its propagation
    diagram: ``bot field --ocean temperate --source-depth 100 --frequency 300 --out tl.png``.
``bot eval``
    Run agents on common seeds and report: ``bot eval --env bot_env/Scenario3-v0 --agent mdp
    --agent ce_mpc --episodes 20 --seed 0 --out DIR`` prints a table and writes
    ``episodes.{csv,json}``, ``summary.json``, ``report.md`` and one episode figure per env.
``bot compare``
    Every agent (classical, the planner, the RL models, the oracle) on every scenario on
    common seeds, into a Markdown/HTML report: ``bot compare --config paper --out DIR``
    (``--quick`` for a few episodes; ``--workers N``, ``--backend ray``). ``bot demo`` is
    ``bot compare --quick``.
``bot render``
    Animate one episode: ``bot render --env bot_env/Scenario3-v0 --agent mdp --seed 0 --out
    episode.gif``.
``bot train``
    Train an RL baseline: ``bot train --algo ppo --env bot_env/Scenario1-v0 --timesteps 100000
    --seed 0``; evaluate it with ``bot eval --agent ppo:runs/ppo/.../model.zip``.
``bot oceans``
    List the shipped oceans.
"""

from __future__ import annotations

import argparse
import re
import shlex
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from bot_env.validation import ConfigError


def _add_field_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "field",
        help="compute a TL field with PyRAM and draw its propagation diagram",
        description="Compute (or load from the cache) the transmission-loss field of a point "
        "source and draw it against range and depth, saturated at 120 dB (the paper's Fig. 1).",
    )
    p.add_argument("--ocean", default="temperate", help="shipped ocean name or YAML path")
    p.add_argument("--source-depth", type=float, default=100.0, help="source depth (m)")
    p.add_argument("--frequency", type=float, default=300.0, help="frequency (Hz)")
    p.add_argument("--max-range", type=float, default=40_000.0, help="last range (m)")
    p.add_argument("--max-depth", type=float, default=1_000.0, help="deepest receiver (m)")
    p.add_argument("--out", type=Path, default=Path("diagram.png"), help="PNG to write")
    p.add_argument("--no-cache", action="store_true", help="do not read or write the disk cache")
    p.set_defaults(func=_cmd_field)


def _cmd_field(args: argparse.Namespace) -> int:
    from bot_env.acoustics.loss_model import TransmissionLossModel
    from bot_env.acoustics.settings import FieldGrid
    from bot_env.render.diagram import draw_tl_diagram

    grid = FieldGrid(max_range=args.max_range, max_depth=args.max_depth)
    model = TransmissionLossModel(
        args.ocean, args.frequency, grid=grid, cache=False if args.no_cache else None
    )
    t0 = time.perf_counter()
    field = model.field(args.source_depth)
    elapsed = time.perf_counter() - t0
    how = "computed" if model.cache is None or model.cache.misses else "loaded from cache"
    print(
        f"field {how} in {elapsed:.2f} s: ocean {model.ocean.name}, {field.frequency:g} Hz, "
        f"source {field.source_depth:g} m, {field.values.shape[1]} ranges x "
        f"{field.values.shape[0]} depths, TL {field.values.min():.1f}-{field.values.max():.1f} dB"
    )
    fig = draw_tl_diagram(field, floor_depth=model.ocean.min_depth)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")
    return 0


DEMO_AGENTS = [
    "no_control",
    "random",
    "greedy",
    "best_fixed_depth",
    "ce_mpc",
    "mdp_paper",
    "mdp",
    "oracle",
]


def _add_eval_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "eval",
        help="evaluate agents on common seeds",
        description="Run each agent on the same seeds of each env (common random numbers) and "
        "report mean cost with 95%% CI, regret against the oracle, paired differences against "
        "the planner, detection and counter-detection, TMA error and compute.",
    )
    p.add_argument("--env", action="append", help="env id (repeatable; 'all' for the four)")
    p.add_argument("--agent", action="append", help="agent name (repeatable)")
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("out/eval"))
    p.add_argument("--no-progress", action="store_true")
    _add_parallel_arguments(p)
    p.set_defaults(func=_cmd_eval)


def _add_parallel_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--workers", type=int, default=None, help="parallel jobs (default: the usable CPUs)"
    )
    p.add_argument(
        "--backend",
        default="local",
        choices=["local", "ray"],
        help="local processes, or Ray (pip install bot_env[ray])",
    )
    p.add_argument(
        "--ray-address",
        default=None,
        help="join this Ray cluster ('auto', 'ray://host:10001'); default: a local Ray",
    )


def _add_compare_parser(sub: argparse._SubParsersAction) -> None:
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
        p.add_argument(
            "--out",
            type=Path,
            default=Path(f"out/{name}"),
            help=f"report folder (default: out/{name})",
        )
        p.add_argument(
            "--quick",
            action="store_true",
            default=quick,
            help="the experiment's quick_episodes instead of its episodes",
        )
        p.add_argument("--episodes", type=int, default=None, help="override the episode count")
        p.add_argument("--env", action="append", help="only these env ids (repeatable)")
        p.add_argument("--models", type=Path, default=None, help="override rl.models")
        p.add_argument("--no-rl", action="store_true", help="leave the RL policies out")
        p.add_argument("--no-animations", action="store_true", help="no GIFs")
        p.add_argument("--no-progress", action="store_true")
        _add_parallel_arguments(p)
        p.set_defaults(func=_cmd_compare)


def _cmd_compare(args: argparse.Namespace) -> int:
    import dataclasses

    from agents.compare import load_experiment, run_compare

    config = load_experiment(args.config)
    if args.env:
        import bot_env

        bad = [e for e in args.env if e not in bot_env.SCENARIO_IDS]
        if bad:
            raise ConfigError(f"env: got {bad}; allowed: {sorted(bot_env.SCENARIO_IDS)}")
        config = dataclasses.replace(config, envs=tuple(args.env))
    if args.models is not None:
        config = dataclasses.replace(config, rl_models=args.models)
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
    )
    print((args.out / "summary.md").read_text() if (args.out / "summary.md").exists() else "")
    print(f"wrote {result['report']} and report.html ({result['elapsed_s']:.0f} s)")
    return 0


def _cmd_eval(args: argparse.Namespace) -> int:
    import bot_env
    from agents.evaluation import (
        REFERENCE_AGENT,
        evaluate,
        format_table,
        make_agent,
        run_episode,
        summarize,
        write_results,
    )
    from agents.parallel import default_workers

    env_ids = args.env or ["all"]
    if "all" in env_ids:
        env_ids = sorted(bot_env.SCENARIO_IDS)
    unknown = [e for e in env_ids if e not in bot_env.SCENARIO_IDS]
    if unknown:
        raise ConfigError(f"env: got {unknown}; allowed: {sorted(bot_env.SCENARIO_IDS)} or all")
    agents = args.agent or DEMO_AGENTS
    if args.episodes < 1:
        raise ConfigError(f"episodes: got {args.episodes}; allowed: an integer >= 1")
    t0 = time.perf_counter()
    results = []
    for env_id in env_ids:
        results += evaluate(
            env_id,
            agents,
            args.episodes,
            args.seed,
            progress=not args.no_progress,
            workers=default_workers() if args.workers is None else args.workers,
            backend=args.backend,
            ray_address=args.ray_address,
        )
    rows = summarize(results)
    table = format_table(rows)
    print(table)
    out = args.out
    write_results(results, rows, out)
    figures = _episode_figures(env_ids, agents, args.seed, out, make_agent, run_episode)
    elapsed = time.perf_counter() - t0
    _write_report(out, table, figures, env_ids, agents, args, elapsed, REFERENCE_AGENT)
    print(f"wrote {out / 'report.md'} ({elapsed:.0f} s)")
    return 0


def _episode_figures(env_ids, agents, seed, out, make_agent, run_episode) -> dict[str, str]:
    """One episode per env (seed ``seed``) of the planner (or the first agent), drawn."""
    import gymnasium as gym

    from bot_env.render.episode import save_episode_png

    name = "mdp" if "mdp" in agents else agents[0]
    figures = {}
    for env_id in env_ids:
        env = gym.make(env_id)
        run_episode(env, make_agent(name, env, seed), seed, env_id)
        safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", name)
        fname = f"episode_{env_id.split('/')[-1]}_{safe}_seed{seed}.png"
        save_episode_png(env.unwrapped, out / fname, dpi=70)
        figures[env_id] = fname
    return figures


def _write_report(out, table, figures, env_ids, agents, args, elapsed, reference) -> None:
    lines = [
        "# bot_env evaluation",
        "",
        f"Command: `bot {args.command} --episodes {args.episodes} --seed {args.seed}` "
        f"(envs: {', '.join(env_ids)}; agents: {', '.join(agents)}); {elapsed:.0f} s.",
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


def _add_train_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "train",
        help="train an RL baseline (stable-baselines3 / sb3-contrib)",
        description="Train an RL baseline; writes runs/<algo>/<env>/<seed>/ with the model, "
        "the resolved config, the learning curve (CSV) and the wall time.",
    )
    p.add_argument(
        "--algo", required=True, choices=["ppo", "dqn", "a2c", "maskable_ppo", "recurrent_ppo"]
    )
    p.add_argument("--env", required=True, help="env id, e.g. bot_env/Scenario1-v0")
    p.add_argument("--timesteps", type=int, required=True)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--config", type=Path, help="hyperparameter YAML (default configs/agents)")
    p.add_argument("--out", type=Path, default=Path("runs"))
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=_cmd_train)


def _cmd_train(args: argparse.Namespace) -> int:
    import bot_env
    from agents.rl import train

    if args.env not in bot_env.SCENARIO_IDS:
        raise ConfigError(f"env: got {args.env!r}; allowed: {sorted(bot_env.SCENARIO_IDS)}")
    if args.timesteps < 1:
        raise ConfigError(f"timesteps: got {args.timesteps}; allowed: an integer >= 1")
    run_dir = train(
        args.algo,
        args.env,
        args.timesteps,
        args.seed,
        args.out,
        args.config,
        progress=not args.no_progress,
    )
    print(f"wrote {run_dir}")
    return 0


def _cmd_oceans(args: argparse.Namespace) -> int:
    from bot_env.ocean import load_ocean, shipped_oceans

    for name in shipped_oceans():
        ocean = load_ocean(name)
        print(f"{name:12s} {ocean.description}")
    return 0


def add_render_parser(sub: argparse._SubParsersAction) -> None:
    """``bot render`` (see :mod:`agents.render_cli`)."""
    from agents.render_cli import add_render_parser as add

    add(sub)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``bot`` (one sub-parser per subcommand)."""
    parser = argparse.ArgumentParser(
        prog="bot", description="bot_env: bearings-only tracking with trajectory control"
    )
    sub = parser.add_subparsers(dest="command", required=True)
    _add_field_parser(sub)
    _add_eval_parser(sub)
    _add_compare_parser(sub)
    add_render_parser(sub)
    _add_train_parser(sub)
    p = sub.add_parser("oceans", help="list the shipped oceans")
    p.set_defaults(func=_cmd_oceans)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``bot`` console script; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    args.argv = argv
    try:
        return int(args.func(args))
    except ConfigError as err:
        print(f"bot {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
