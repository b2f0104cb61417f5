r"""Tune an RL baseline's hyperparameters with Optuna (TPE, median pruner), as rl-zoo3 does.

    python scripts/tune_rl.py --algo maskable_ppo --env bot_env/Scenario1-v0 --trials 30 \
        --timesteps 300000 --seed 0 --out runs/tuning [--n-envs 64] [--eval-episodes 50] \
        [--eval-every 50000] [--workers 1] [--storage postgresql://USER@HOST/DB]

Each trial samples hyperparameters, trains ``--timesteps`` steps on the native vector env
(``--n-envs`` episodes at once, training seeds ``seed .. seed + n_envs - 1``) and is scored by
the held-out mean cost per step (dB, lower is better) of its final policy over
``--eval-episodes`` fixed episodes (seeds 1_000_000 + seed onwards); intermediate evaluations
every ``--eval-every`` steps feed the median pruner. The study lives in
``<out>/<algo>/<env>/<seed>/``: ``study.db`` (Optuna, SQLite), ``trials.csv``, ``best.yaml``
(for ``bot train --config``) and ``study.json`` (budget, settings, seeds, versions, sessions).

``--trials`` is the study's budget of finished trials: running the same command again resumes
the study and runs only the missing trials (raise ``--trials`` to extend it). A resumed study
must keep every other setting. One worker is deterministic given the seed; ``--workers 2``
runs two trials at a time (not deterministic). ``--storage URL`` keeps the study in that
database instead of ``study.db``: the same command on several machines, with the same URL,
adds trials to one study (docs/cluster.md); ``--backend ray [--ray-address HOST:PORT]`` runs
the ``--workers`` as Ray tasks (on a cluster with a ``--storage`` URL). The recorded command
names paths from the repository root, a folder outside it ``<runs>/<name>``, and hides a
URL's password (as ``scripts/train_baselines.py``). See ``agents/experiments/tuning.py`` and
docs/rl.md.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bot_env.validation import ConfigError  # noqa: E402

# agents.experiments.tuning_space.TUNABLE_ALGOS (checked there)
ALGOS = ("maskable_ppo", "ppo", "dqn")


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--algo", required=True, help=f"one of {', '.join(ALGOS)}")
    p.add_argument("--env", required=True, help="env id, e.g. bot_env/Scenario1-v0")
    p.add_argument("--trials", type=int, required=True, help="finished trials of the study")
    p.add_argument("--timesteps", type=int, required=True, help="training steps per trial")
    p.add_argument("--seed", type=int, default=0, help="study seed (default 0)")
    p.add_argument("--out", type=Path, default=Path("runs/tuning"), help="root folder")
    p.add_argument("--n-envs", type=int, default=64, help="training envs, a power of two")
    p.add_argument("--eval-episodes", type=int, default=50, help="held-out episodes (50)")
    p.add_argument(
        "--eval-every",
        type=int,
        default=None,
        help="steps between evaluations (default 50000, or --timesteps if smaller)",
    )
    p.add_argument("--workers", type=int, default=1, help="trials at a time (1)")
    p.add_argument("--config", type=Path, default=None, help="base hyperparameter YAML")
    p.add_argument(
        "--sampler-startup-trials", type=int, default=10, help="random trials before TPE (10)"
    )
    p.add_argument("--pruner", default="median", help="median (default) or none")
    p.add_argument("--pruner-startup-trials", type=int, default=5, help="trials before pruning (5)")
    p.add_argument(
        "--warmup-steps", type=int, default=None, help="no pruning before (timesteps // 3)"
    )
    p.add_argument(
        "--enqueue-best-of",
        type=Path,
        nargs="+",
        default=[],
        metavar="STUDY_DIR",
        help="first try these studies' best trials, in order (e.g. scenario 1's on scenario 3)",
    )
    p.add_argument(
        "--backend",
        default="local",
        help="local (processes, default) or ray (tasks on a local Ray or --ray-address)",
    )
    p.add_argument(
        "--ray-address", default=None, help="a running Ray cluster (HOST:PORT; needs --storage)"
    )
    p.add_argument(
        "--storage",
        default=None,
        metavar="URL",
        help="the study's database (SQLAlchemy URL, e.g. postgresql://USER@HOST/DB) shared by "
        "workers on several machines; default: <out>/<algo>/<env>/<seed>/study.db",
    )
    return p


def recorded_command(words: list[str]) -> str:
    """The command line as ``study.json`` records it: portable paths, no password."""
    from agents.experiments.portable import portable_command
    from agents.experiments.tuning_config import shown_storage

    shown = list(words)
    for i, word in enumerate(shown):
        if word == "--storage" and i + 1 < len(shown):
            shown[i + 1] = shown_storage(shown[i + 1])
        elif word.startswith("--storage="):
            shown[i] = "--storage=" + shown_storage(word.partition("=")[2])
    return portable_command(["python", "scripts/tune_rl.py", *shown])


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        import bot_env  # noqa: F401  (registers the env ids)
        from agents.experiments.tuning import run_study
        from agents.experiments.tuning_config import StudyConfig

        cfg = StudyConfig(
            algo=args.algo,
            env_id=args.env,
            trials=args.trials,
            timesteps=args.timesteps,
            seed=args.seed,
            out=args.out,
            n_envs=args.n_envs,
            eval_episodes=args.eval_episodes,
            eval_every=args.eval_every
            if args.eval_every is not None
            else min(50_000, args.timesteps),
            workers=args.workers,
            sampler_startup_trials=args.sampler_startup_trials,
            pruner=args.pruner,
            pruner_startup_trials=args.pruner_startup_trials,
            pruner_warmup_steps=args.warmup_steps,
            config_path=args.config,
            enqueue_best_of=tuple(args.enqueue_best_of),
            storage=args.storage,
            backend=args.backend,
            ray_address=args.ray_address,
        ).checked()
        if cfg.eval_episodes < 50:
            print(
                f"note: --eval-episodes {cfg.eval_episodes} is below the 50 a real study "
                "should use (noisy scores)",
                file=sys.stderr,
            )
        print(f"study {cfg.study_name} in {cfg.study_dir}", flush=True)
        words = sys.argv[1:] if argv is None else argv
        study = run_study(cfg, command=recorded_command(words))
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    from agents.experiments.tuning_record import best_trial

    best = best_trial(study)
    folder = cfg.study_dir
    if best is None:
        print(f"no complete trial yet (all pruned); the record is in {folder}")
    else:
        print(
            f"best: trial {best.number}, {best.value:.3f} dB/step held-out mean cost; "
            f"hyperparameters in {folder / 'best.yaml'}"
        )
    print(f"record: {folder / 'trials.csv'}, {folder / 'study.json'}, {folder / 'study.db'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
