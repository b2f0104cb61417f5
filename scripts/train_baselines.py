"""Train the RL baselines of every scenario and write ``models/`` with a manifest.

    python scripts/train_baselines.py --timesteps 100000 --seeds 0 1 2 --workers 2

Each (algo, scenario, seed) is one independent ``agents.rl.train`` run, ``--workers`` at a
time on local processes or on Ray (``--backend ray [--ray-address ADDR]``, see
``agents/experiments/parallel.py``); the final models are copied to
``models/<algo>/<env>/<seed>.zip`` (with their ``vecnormalize.pkl``) and
``models/manifest.json`` records, for each, the command, seed, steps, wall time and library
versions.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from agents.experiments.parallel import BACKENDS, run_jobs  # noqa: E402
from agents.rl.algorithms import ALGOS  # noqa: E402
from bot_env.registration import SCENARIO_IDS  # noqa: E402


def _job(algo: str, env_id: str, seed: int, timesteps: int, runs: str, command: str) -> dict:
    import bot_env  # noqa: F401  (registers the ids in the worker)
    from agents.rl.train import train

    run_dir = train(algo, env_id, timesteps, seed, runs, progress=False, command=command)
    return {
        "algo": algo,
        "env": env_id,
        "seed": seed,
        "run_dir": str(run_dir),
        **json.loads((run_dir / "run.json").read_text()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--algos", nargs="+", choices=list(ALGOS), default=["ppo", "maskable_ppo", "dqn"]
    )
    parser.add_argument(
        "--envs", nargs="+", choices=sorted(SCENARIO_IDS), default=sorted(SCENARIO_IDS)
    )
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--timesteps", type=int, default=100_000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--backend", default="local", choices=list(BACKENDS))
    parser.add_argument("--ray-address", default=None, help="an existing Ray cluster")
    parser.add_argument(
        "--runs", default=str(ROOT / "runs"), help="run folders (shared by all nodes on Ray)"
    )
    parser.add_argument("--models", default=str(ROOT / "models"))
    args = parser.parse_args()
    command = " ".join(["scripts/train_baselines.py", *sys.argv[1:]])
    jobs = [
        (a, e, s, args.timesteps, args.runs, command)
        for e in args.envs
        for a in args.algos
        for s in args.seeds
    ]
    models = Path(args.models)
    manifest_path = models / "manifest.json"
    manifest = json.loads(manifest_path.read_text()) if manifest_path.exists() else []

    def save(_: int, rec: dict) -> None:  # as each run finishes, so a crash loses nothing
        nonlocal manifest
        dest = models / rec["algo"] / rec["env"].replace("/", "_")
        dest.mkdir(parents=True, exist_ok=True)
        run_dir = Path(rec.pop("run_dir"))
        shutil.copy(run_dir / "model.zip", dest / f"{rec['seed']}.zip")
        if (run_dir / "vecnormalize.pkl").exists():
            shutil.copy(run_dir / "vecnormalize.pkl", dest / f"{rec['seed']}.vecnormalize.pkl")
        shutil.copy(run_dir / "learning_curve.csv", dest / f"{rec['seed']}.learning_curve.csv")
        rec["model"] = str((dest / f"{rec['seed']}.zip").relative_to(models))
        manifest = [
            m
            for m in manifest
            if (m["algo"], m["env"], m["seed"]) != (rec["algo"], rec["env"], rec["seed"])
        ]
        manifest.append(rec)
        manifest_path.write_text(json.dumps(manifest, indent=2))
        print(
            f"{rec['algo']:13s} {rec['env']:22s} seed {rec['seed']}: "
            f"{rec['timesteps']} steps in {rec['wall_time_s']:.0f} s",
            flush=True,
        )

    run_jobs(
        _job,
        jobs,
        workers=args.workers,
        backend=args.backend,
        ray_address=args.ray_address,
        on_result=save,
    )
    print(f"wrote {manifest_path}", file=sys.stderr)


if __name__ == "__main__":
    main()
