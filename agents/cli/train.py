"""``bot train``: train an RL baseline with rl-zoo3's options (docs/rl_researchers.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

from agents.cli.common import SubParsers
from agents.rl.algorithms import ALGOS, canonical_algo
from agents.rl.hyperparameters import VEC_KINDS
from bot_env.registration import check_env_id
from bot_env.validation import as_int


def add_parser(sub: SubParsers) -> None:
    """Register ``bot train``."""
    p = sub.add_parser(
        "train",
        help="train an RL baseline (stable-baselines3 / sb3-contrib)",
        description="Train an RL baseline into a new run folder runs/<algo>/<env>/<seed>/ "
        "(<seed>_2, <seed>_3, ... when the seed has runs: never overwritten) with the final "
        "and the best model, each with its VecNormalize statistics, the resolved config "
        "(an rl-zoo3 entry), the learning curve (reward and cost per evaluation, CSV), "
        "TensorBoard logs and run.json. Options as rl-zoo3's train.py names them.",
    )
    _add_run_arguments(p)
    _add_env_arguments(p)
    _add_override_arguments(p)
    p.set_defaults(func=run)


def _add_run_arguments(p: argparse.ArgumentParser) -> None:
    """What to train and where: the algorithm, env, steps, seed, config file and run root."""
    p.add_argument(
        "--algo",
        required=True,
        type=canonical_algo,
        choices=list(ALGOS),
        help="the algorithm (rl-zoo3's names ppo_lstm and ppo_mask too: recurrent_ppo and "
        "maskable_ppo)",
    )
    p.add_argument("--env", required=True, help="env id, e.g. bot_env/Scenario1-v0")
    p.add_argument(
        "-n",
        "--n-timesteps",
        "--timesteps",
        dest="timesteps",
        type=int,
        default=None,
        help="training steps, rounded up to whole rollouts (default: n_timesteps of the "
        "hyperparameter entry)",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=None,
        help="training envs use seeds SEED.., the evaluation env 1000000+SEED (default: 0, or "
        "the seed of the run continued with -i)",
    )
    p.add_argument(
        "-conf",
        "--conf-file",
        "--config",
        dest="config",
        type=Path,
        help="hyperparameter YAML in rl-zoo3's format, or a run's config.yaml (default: "
        "configs/agents/ALGO.yaml; with -i, what the model was trained with, from its run "
        "record or its models/manifest.json record: given, it wins over them)",
    )
    p.add_argument(
        "-f",
        "--log-folder",
        "--out",
        dest="out",
        type=Path,
        default=Path("runs"),
        help="root of the run folders (default: runs)",
    )


def _add_env_arguments(p: argparse.ArgumentParser) -> None:
    """The training envs, the held-out evaluations, the checkpoints and TensorBoard logs."""
    p.add_argument(
        "--vec-env",
        "--vec",
        dest="vec",
        choices=list(VEC_KINDS),
        default=None,
        help="training envs: SB3's DummyVecEnv or SubprocVecEnv of BOTEnvs, or the native "
        "vector env (bot_env.envs.vector_env; the same episodes, many times faster) "
        "(default: the entry's vec, else dummy)",
    )
    p.add_argument(
        "--n-envs", type=int, default=None, help="parallel training episodes (default: entry's)"
    )
    p.add_argument(
        "--eval-freq",
        type=int,
        default=None,
        help="evaluate on held-out episodes every N steps; <= 0: never, and no best model "
        "(default: 10000)",
    )
    p.add_argument(
        "--eval-episodes",
        type=int,
        default=None,
        help="held-out episodes per evaluation (default: 10)",
    )
    p.add_argument(
        "--save-freq",
        type=int,
        default=-1,
        help="a checkpoint (model and statistics) every N steps; <= 0: none (default: -1)",
    )
    p.add_argument(
        "-tb",
        "--tensorboard-log",
        default=None,
        help="TensorBoard log folder; '' for none (default: tb/ in the run folder)",
    )


def _add_override_arguments(p: argparse.ArgumentParser) -> None:
    """Scenario and hyperparameter overrides, verbosity, continued training, logging, progress."""
    p.add_argument(
        "--env-kwargs",
        nargs="+",
        metavar="KEY:VALUE",
        default=None,
        help="scenario overrides, e.g. horizon_steps:20 (values: Python literals or YAML)",
    )
    p.add_argument(
        "-params",
        "--hyperparams",
        nargs="+",
        metavar="KEY:VALUE",
        default=None,
        help="override hyperparameters, e.g. learning_rate:1e-4 n_steps:128 "
        "policy_kwargs:'dict(net_arch=[32])'; checked against the algorithm before training",
    )
    p.add_argument(
        "--verbose",
        type=int,
        choices=[0, 1, 2],
        default=1,
        help="0: quiet; 1: SB3's logger (reward, loss, fps) and a line per evaluation; "
        "2: SB3's debug output (default: 1)",
    )
    p.add_argument(
        "-i",
        "--trained-agent",
        type=Path,
        default=None,
        help="continue training this model into a new run folder, with its own VecNormalize "
        "statistics and the hyperparameters, n_envs, vec env and env kwargs it was trained "
        "with (its run record, else its models/manifest.json record; refused without one "
        "unless --config is given); one line says which",
    )
    p.add_argument(
        "--log-interval",
        type=int,
        default=None,
        help="SB3's log_interval: rollouts (PPO, A2C) or episodes (DQN) between two logger "
        "tables (default: SB3's; DQN 100)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    """Train one model and print its run folder."""
    from agents.experiments import outputs
    from agents.rl.train import train
    from agents.rl.zoo import parse_pairs

    check_env_id(args.env)
    outputs.check_out_dir(args.out, "out")  # as bot eval and bot compare: before any work
    if args.timesteps is not None:
        as_int(args.timesteps, "n-timesteps", ge=1)
    if args.seed is not None:
        as_int(args.seed, "seed", ge=0)
    overrides: dict = {}
    if args.vec is not None:
        overrides["vec"] = args.vec
    if args.n_envs is not None:
        overrides["n_envs"] = as_int(args.n_envs, "n-envs", ge=1)
    if args.eval_freq is not None:
        overrides["eval_freq"] = args.eval_freq
    if args.eval_episodes is not None:
        overrides["eval_episodes"] = as_int(args.eval_episodes, "eval-episodes", ge=1)
    if args.log_interval is not None:
        as_int(args.log_interval, "log-interval", ge=1)
    tb = args.tensorboard_log
    run_dir = train(
        args.algo,
        args.env,
        args.timesteps,
        args.seed,
        args.out,
        args.config,
        progress=not args.no_progress,
        env_kwargs=parse_pairs(args.env_kwargs, "--env-kwargs"),
        overrides=overrides,
        hyperparams=parse_pairs(args.hyperparams, "--hyperparams"),
        verbose=args.verbose,
        save_freq=args.save_freq,
        tensorboard_log=True if tb is None else (tb or None),
        trained_agent=args.trained_agent,
        log_interval=args.log_interval,
    )
    print(f"wrote {run_dir}")
    return 0
