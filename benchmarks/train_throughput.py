"""Training throughput: PPO and MaskablePPO steps/s end to end, before and after the vector env.

    python benchmarks/train_throughput.py                         # scenarios 1 and 3
    python benchmarks/train_throughput.py --steps 32768 --algo ppo --json out/bench_train.json

Each row is one ``bot train`` run (:func:`agents.rl.train.train`, evaluation and TensorBoard
off, one torch thread) of ``--steps`` steps, timed around ``model.learn`` as ``run.json``'s
``wall_time_s``: the env, the rollouts, VecNormalize and the gradient steps together. Three
set-ups per (algorithm, scenario), all in the same run:

* ``before``: the first committed models' set-up — SB3's ``DummyVecEnv`` of 8 ``BOTEnv``s and
  the hyperparameters of ``configs/agents/<algo>.yaml`` (scenarios with TMA train with the
  numba UKF, as ``bot train`` always did);
* ``dummy-64``: the campaign's hyperparameters (``configs/agents/converged/``: 64 envs × 256
  steps, minibatches of 1024, 10 epochs) on ``DummyVecEnv`` — the env's share, apart;
* ``after``: the campaign's set-up — the same hyperparameters on the native vector env
  (``--vec native``), which is how every model of ``models/`` was trained.

The ratios are to ``before`` of the same (algorithm, scenario). Run folders go to a temporary
folder and are deleted. ``--json`` writes ``{"meta": {...}, "rows": [...]}``
(``benchmarks/common.py``).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import warnings
from pathlib import Path

from common import write_json  # benchmarks/common.py: {"meta", "rows"} JSON

from agents.rl.train import train

ROOT = Path(__file__).resolve().parent.parent
CONVERGED = ROOT / "configs" / "agents" / "converged"
#: (name, hyperparameter folder (None: configs/agents/), training vector env)
SETUPS = (
    ("before", None, "dummy"),
    ("dummy-64", CONVERGED, "dummy"),
    ("after", CONVERGED, "native"),
)


def measure(
    algo: str,
    env_id: str,
    steps: int,
    setup: tuple[str, Path | None, str],
    hyperparams: dict | None = None,
) -> dict:
    """One timed training run of ``setup`` (an entry of :data:`SETUPS`); its row.

    ``hyperparams`` update the entry (the tests' short rollouts; the benchmark passes none).
    """
    name, folder, vec = setup
    config = folder / f"{algo}.yaml" if folder is not None else None
    overrides = {"vec": vec, "eval_freq": 0}
    with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a diverged TMA estimate clipped
        run = train(
            algo,
            env_id,
            timesteps=steps,
            seed=0,
            out_root=tmp,
            config_path=config,
            progress=False,
            overrides=overrides,
            hyperparams=hyperparams,
            tensorboard_log=False,
        )
        info = json.loads((run / "run.json").read_text())
    return {
        "algo": algo,
        "env": env_id,
        "setup": name,
        "vec": vec,
        "n_envs": info["n_envs"],
        "hyperparameters": str((config or ROOT / f"configs/agents/{algo}.yaml").relative_to(ROOT)),
        "timesteps": info["timesteps"],
        "wall_s": round(info["wall_time_s"], 3),
        "steps_per_s": round(info["timesteps"] / info["wall_time_s"], 1),
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=65_536, help="training steps per run")
    parser.add_argument("--algo", nargs="+", default=["ppo", "maskable_ppo"])
    parser.add_argument(
        "--env", nargs="+", default=["bot_env/Scenario1-v0", "bot_env/Scenario3-v0"]
    )
    parser.add_argument("--json")
    args = parser.parse_args()
    rows = []
    print(
        f"{'algo':<14} {'env':<22} {'setup':<9} {'vec':<7} {'envs':>4} {'steps':>7} "
        f"{'wall s':>7} {'steps/s':>8} {'ratio':>6}",
        flush=True,
    )
    for algo in args.algo:
        for env_id in args.env:
            base = None
            for setup in SETUPS:
                row = measure(algo, env_id, args.steps, setup)
                base = base or row["steps_per_s"]
                row["ratio_to_before"] = round(row["steps_per_s"] / base, 2)
                rows.append(row)
                print(
                    f"{algo:<14} {env_id:<22} {row['setup']:<9} {row['vec']:<7} "
                    f"{row['n_envs']:>4} {row['timesteps']:>7} {row['wall_s']:>7.1f} "
                    f"{row['steps_per_s']:>8.0f} {row['ratio_to_before']:>6.2f}",
                    flush=True,
                )
    write_json(args.json, rows)


if __name__ == "__main__":
    main()
