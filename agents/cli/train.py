"""``bot train``: train an RL baseline (stable-baselines3 / sb3-contrib)."""

from __future__ import annotations

import argparse
from pathlib import Path

from agents.rl.algorithms import ALGOS
from agents.rl.hyperparameters import VEC_KINDS
from bot_env.registration import check_env_id
from bot_env.validation import as_int


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``bot train``."""
    p = sub.add_parser(
        "train",
        help="train an RL baseline (stable-baselines3 / sb3-contrib)",
        description="Train an RL baseline; writes runs/<algo>/<env>/<seed>/ with the model, "
        "the resolved config, the learning curve (CSV) and the wall time.",
    )
    p.add_argument("--algo", required=True, choices=list(ALGOS), help="the algorithm")
    p.add_argument("--env", required=True, help="env id, e.g. bot_env/Scenario1-v0")
    p.add_argument("--timesteps", type=int, required=True, help="training steps")
    p.add_argument(
        "--seed", type=int, default=0, help="training envs use seeds SEED.. (default: 0)"
    )
    p.add_argument(
        "--config", type=Path, help="hyperparameter YAML (default: configs/agents/ALGO.yaml)"
    )
    p.add_argument(
        "--out", type=Path, default=Path("runs"), help="run folders root (default: runs)"
    )
    p.add_argument(
        "--vec",
        choices=list(VEC_KINDS),
        default=None,
        help="training envs: SB3's DummyVecEnv of BOTEnvs, or the native vector env "
        "(bot_env.envs.vector_env; many times faster) (default: the hyperparameter file's)",
    )
    p.add_argument("--n-envs", type=int, default=None, help="parallel training episodes")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Train one model and print its run folder."""
    from agents.rl.train import train

    check_env_id(args.env)
    as_int(args.timesteps, "timesteps", ge=1)
    overrides = {}
    if args.vec is not None:
        overrides["vec"] = args.vec
    if args.n_envs is not None:
        overrides["n_envs"] = as_int(args.n_envs, "n-envs", ge=1)
    run_dir = train(
        args.algo,
        args.env,
        args.timesteps,
        args.seed,
        args.out,
        args.config,
        progress=not args.no_progress,
        overrides=overrides,
    )
    print(f"wrote {run_dir}")
    return 0
