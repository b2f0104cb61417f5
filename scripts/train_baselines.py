"""Train the RL baselines of every scenario and write ``models/`` with a manifest.

    python scripts/train_baselines.py --timesteps 100000 --seeds 0 1 2 --workers 2
    python scripts/train_baselines.py --config-dir configs/agents/converged \
        --algos ppo maskable_ppo maskable_ppo_planner --skip-done --workers 2   # issue 12

Each (algo, scenario, seed) is one independent ``agents.rl.train`` run, ``--workers`` at a
time on local processes or on Ray (``--backend ray [--ray-address ADDR]``, see
``agents/experiments/parallel.py``); the final models are copied to
``models/<algo>/<env>/<seed>.zip`` (with their ``vecnormalize.pkl``) and
``models/manifest.json`` records, for each, the command, seed, steps, wall time and library
versions, and the SHA-256 of the model file and of its statistics (``model_sha256``,
``vecnormalize_sha256``: loading refuses files that do not have them, docs/rl.md); the copied
zip's ``tensorboard_log`` is made portable as the record's paths are.

``--algos`` takes algorithm names and variants (``agents.rl.algorithms.RL_VARIANTS``: e.g.
``maskable_ppo_planner``, MaskablePPO with the planner's observation features, trained with
MaskablePPO's hyperparameters); a variant's models go to ``models/<variant>/`` and its records
carry ``name``. Jobs run seed by seed (every algorithm and scenario of seed 0 first), so a
campaign cut short has whole seeds; ``--skip-done`` skips those whose model the manifest
already has with at least the requested steps (a campaign resumed in a later session).
Campaigns may share a models folder: each finished run is merged into the manifest as it is
on disk, under a lock. ``--extend`` continues instead each run the manifest has with fewer
steps than ``--timesteps`` (from its final model and VecNormalize statistics, as ``bot train
-i``, for the steps it lacks; runs the manifest does not have are trained from scratch): its
record then counts the steps and wall time of both parts (``timesteps``: the total;
``timesteps_requested``: the continuation's share; ``extended_from``: the earlier record,
itself with its ``extended_from`` after a second extension; its ``model`` and the new
record's ``trained_agent`` name the file that now holds the continued model — the earlier
one is in the earlier run's folder under ``--runs``), and its learning curve is the
parts' joined (the continued run keeps counting steps). Before anything trains, each
continuation is checked: its model, statistics and curve are there, and the hyperparameter
entry it would use (``--config-dir``), its env options and its ``n_envs`` are the earlier
part's (the budget and the evaluation settings may differ: they do not change the
training). The continuation's training envs restart from the run's seed, so they replay the
first part's first episodes (with another policy); its evaluations replay its own held-out
episodes (``agents.rl.train``), whose points the flatness check reads on their own.
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import json
import os
import shutil
import sys
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from agents.experiments.parallel import BACKENDS, probe_ray_address, run_jobs  # noqa: E402
from agents.experiments.portable import portable_command, portable_path  # noqa: E402
from agents.rl.algorithms import ALGOS, RL_VARIANTS, variant_algo  # noqa: E402
from agents.rl.model_files import file_hashes, set_tensorboard_log, tensorboard_log  # noqa: E402
from bot_env.registration import ALL_SCENARIO_IDS, SCENARIO_IDS  # noqa: E402
from bot_env.validation import ConfigError  # noqa: E402


def portable_tensorboard(value: object, runs: str | Path) -> object:
    """A model zip's ``tensorboard_log`` as a record names a path (:func:`portable_path`).

    A folder under ``runs`` (``--runs``) keeps its path from there: ``<runs>/runs/ppo/...``
    for ``--runs /any/where/runs``; None and relative values are kept.
    """
    if not isinstance(value, str) or not os.path.isabs(value):
        return value
    full, root = Path(value).resolve(), Path(runs).resolve()
    if full.is_relative_to(root):
        return f"{portable_path(root)}/{full.relative_to(root).as_posix()}"
    return portable_path(full)


def _job(
    name: str,
    env_id: str,
    seed: int,
    timesteps: int | None,
    runs: str,
    command: str,
    config_dir: str | None,
    trained_agent: str | None = None,
) -> dict:
    import bot_env  # noqa: F401  (registers the ids in the worker)
    from agents.rl.train import train

    algo, env_kwargs = variant_algo(name)
    config = str(Path(config_dir) / f"{algo}.yaml") if config_dir else None
    run_dir = train(
        algo,
        env_id,
        timesteps,
        seed,
        str(Path(runs) / name) if name != algo else runs,
        config_path=config,
        env_kwargs=env_kwargs or None,
        progress=False,
        command=command,
        trained_agent=trained_agent,
    )
    info = json.loads((run_dir / "run.json").read_text())
    return {
        "name": name,
        **info,
        "algo": algo,
        "env": env_id,
        "seed": seed,
        "run_dir": str(run_dir),
    }


def _record(manifest: list[dict], name: str, env_id: str, seed: int) -> dict | None:
    """The manifest's record of (name, env, seed), or None."""
    for rec in manifest:
        if (rec.get("name", rec["algo"]), rec["env"], rec["seed"]) == (name, env_id, seed):
            return rec
    return None


def _done(manifest: list[dict], name: str, env_id: str, seed: int, steps: int | None) -> bool:
    """Whether ``manifest`` has the model of (name, env, seed) with ``steps`` or more."""
    rec = _record(manifest, name, env_id, seed)
    return rec is not None and (steps is None or int(rec["timesteps"]) >= steps)


def _write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file: a reader never sees half of it."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


@contextlib.contextmanager
def _locked(manifest_path: Path) -> Iterator[None]:
    """Hold an exclusive lock on ``<manifest>.lock`` (campaigns sharing a models folder)."""
    manifest_path.parent.mkdir(parents=True, exist_ok=True)
    with open(manifest_path.with_suffix(".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def _check_extension(earlier: dict, name: str, models: Path, config_dir: str | None) -> None:
    """Refuse, before training, a continuation that could not be joined to ``earlier``."""
    from agents.rl.hyperparameters import hyperparameter_file, load_hyperparameters
    from agents.rl.training_callbacks import CURVE_FIELDS

    algo, env_kwargs = variant_algo(name)
    what = f"{name} {earlier['env']} seed {earlier['seed']}"
    model = models / earlier["model"]
    curve = model.with_name(f"{model.stem}.learning_curve.csv")
    needed = [model, curve] + (
        [model.with_name(f"{model.stem}.vecnormalize.pkl")] * bool(earlier["normalize"])
    )
    missing = [str(p) for p in needed if not p.is_file()]
    if missing:
        raise SystemExit(
            f"extend: {what}: got no {missing}; allowed: a models folder as "
            "train_baselines wrote it"
        )
    if curve.read_text().splitlines()[0] != ",".join(CURVE_FIELDS):
        raise SystemExit(f"extend: {what}: {curve} has other columns than {CURVE_FIELDS}")
    config = Path(config_dir) / f"{algo}.yaml" if config_dir else None
    source = Path(earlier["options"]["hyperparameters"])
    if not source.is_absolute():
        source = ROOT / source
    if not source.is_file():
        raise SystemExit(f"extend: {what}: its hyperparameter file {source} is not here")
    now = load_hyperparameters(algo, earlier["env"], config)
    before = load_hyperparameters(algo, earlier["env"], source)
    if _training_part(now) != _training_part(before):
        raise SystemExit(
            f"extend: {what}: --config-dir gives {hyperparameter_file(algo, config)}, whose "
            f"entry differs from that of the first part ({source}); allowed: --config-dir "
            f"{source.parent}"
        )
    if int(now.get("n_envs", earlier["n_envs"])) != int(earlier["n_envs"]):
        raise SystemExit(f"extend: {what}: n_envs {now.get('n_envs')} != {earlier['n_envs']}")
    changed = {k: v for k, v in env_kwargs.items() if earlier["env_kwargs"].get(k) != v}
    if changed:
        raise SystemExit(f"extend: {what}: env options {changed} differ from the first part's")


#: entry keys that do not change what is trained: the budget and the held-out evaluation
NOT_TRAINING = ("n_timesteps", "eval_freq", "eval_episodes")


def _training_part(entry: dict) -> dict:
    """A hyperparameter entry without :data:`NOT_TRAINING` (what a continuation must keep)."""
    return {k: v for k, v in entry.items() if k not in NOT_TRAINING}


def _extended(earlier: dict, rec: dict, curve: Path, dest_curve: Path) -> dict:
    """``rec`` (a continued run's record) as one run's: steps, wall time and curve summed.

    Writes the joined learning curve to ``dest_curve`` (``earlier``'s part is read there).
    """
    first = dest_curve.read_text().splitlines()
    second = curve.read_text().splitlines()
    if first[0] != second[0]:
        raise SystemExit(f"extend: the curves {dest_curve} and {curve} have other columns")
    _write_atomic(dest_curve, "\n".join(first + second[1:]) + "\n")
    rec = dict(rec)
    rec["extended_from"] = earlier
    rec["timesteps"] = int(rec["total_timesteps"])
    rec["wall_time_s"] = float(earlier["wall_time_s"]) + float(rec["wall_time_s"])
    return rec


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--algos",
        nargs="+",
        choices=list(ALGOS) + list(RL_VARIANTS),
        default=["ppo", "maskable_ppo", "dqn"],
    )
    parser.add_argument(
        "--envs", nargs="+", choices=sorted(ALL_SCENARIO_IDS), default=sorted(SCENARIO_IDS)
    )
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument(
        "--timesteps",
        type=int,
        default=None,
        help="training steps per run (default: n_timesteps of each hyperparameter entry)",
    )
    parser.add_argument(
        "--config-dir",
        default=None,
        help="hyperparameters <DIR>/<algo>.yaml (a variant: its algorithm's; "
        "default: configs/agents/)",
    )
    parser.add_argument(
        "--skip-done",
        action="store_true",
        help="skip runs whose model the manifest has with at least the requested steps",
    )
    parser.add_argument(
        "--extend",
        action="store_true",
        help="continue the manifest's runs with fewer than --timesteps steps to that many "
        "(as bot train -i), instead of training them again; runs it does not have are "
        "trained from scratch",
    )
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--backend", default="local", choices=list(BACKENDS))
    parser.add_argument("--ray-address", default=None, help="an existing Ray cluster")
    parser.add_argument(
        "--runs", default=str(ROOT / "runs"), help="run folders (shared by all nodes on Ray)"
    )
    parser.add_argument("--models", default=str(ROOT / "models"))
    args = parser.parse_args()
    if args.backend == "ray":
        _probe_or_exit(args.ray_address)  # before anything is read or trained
    command = portable_command(["scripts/train_baselines.py", *sys.argv[1:]])
    models = Path(args.models)
    manifest_path = models / "manifest.json"
    manifest = json.loads(manifest_path.read_text()) if manifest_path.exists() else []
    if args.extend and args.timesteps is None:
        parser.error("--extend needs --timesteps (the steps each run is continued to)")
    jobs = []
    for s in args.seeds:
        for e in args.envs:
            for a in args.algos:
                if (args.skip_done or args.extend) and _done(manifest, a, e, s, args.timesteps):
                    continue
                earlier = _record(manifest, a, e, s) if args.extend else None
                if earlier is None:
                    jobs.append((a, e, s, args.timesteps, args.runs, command, args.config_dir))
                else:
                    _check_extension(earlier, a, models, args.config_dir)
                    more = args.timesteps - int(earlier["timesteps"])
                    path = str(models / earlier["model"])
                    jobs.append((a, e, s, more, args.runs, command, args.config_dir, path))
    print(f"{len(jobs)} runs to train", file=sys.stderr, flush=True)

    def save(_: int, rec: dict) -> None:  # as each run finishes, so a crash loses nothing
        with _locked(manifest_path):
            _save(rec)

    def _save(rec: dict) -> None:
        nonlocal manifest
        if manifest_path.exists():  # another campaign on the same folder may have written
            manifest = json.loads(manifest_path.read_text())
        dest = models / rec["name"] / rec["env"].replace("/", "_")
        dest.mkdir(parents=True, exist_ok=True)
        run_dir = Path(rec.pop("run_dir"))
        earlier = _record(manifest, rec["name"], rec["env"], rec["seed"])
        curve = dest / f"{rec['seed']}.learning_curve.csv"
        if rec.get("trained_agent") and earlier is not None:
            rec = _extended(earlier, rec, run_dir / "learning_curve.csv", curve)
        else:
            shutil.copy(run_dir / "learning_curve.csv", curve)
        model_file = dest / f"{rec['seed']}.zip"
        shutil.copy(run_dir / "model.zip", model_file)
        stats = None
        if (run_dir / "vecnormalize.pkl").exists():
            stats = dest / f"{rec['seed']}.vecnormalize.pkl"
            shutil.copy(run_dir / "vecnormalize.pkl", stats)
        tb = tensorboard_log(model_file)  # the zip names no folder of this machine
        set_tensorboard_log(model_file, portable_tensorboard(tb, args.runs))
        rec["model"] = str(model_file.relative_to(models))
        rec.update(file_hashes(model_file, stats))  # checked before the files are loaded
        if rec.get("trained_agent"):  # the continued model: the file ``model`` names now
            rec["trained_agent"] = f"{portable_path(models)}/{rec['model']}"
        source = Path(rec["options"]["hyperparameters"])
        if source.is_absolute() and source.resolve().is_relative_to(ROOT):  # else kept whole:
            rec["options"]["hyperparameters"] = portable_path(source)  # --extend reads it
        manifest = [
            m
            for m in manifest
            if (m.get("name", m["algo"]), m["env"], m["seed"])
            != (rec["name"], rec["env"], rec["seed"])
        ]
        if rec["name"] == rec["algo"]:
            del rec["name"]  # the records of the plain algorithms keep their old keys
        manifest.append(rec)
        _write_atomic(manifest_path, json.dumps(manifest, indent=2))
        print(
            f"{rec.get('name', rec['algo']):21s} {rec['env']:22s} seed {rec['seed']}: "
            f"{rec['timesteps']} steps in {rec['wall_time_s']:.0f} s",
            flush=True,
        )

    try:
        run_jobs(
            _job,
            jobs,
            workers=args.workers,
            backend=args.backend,
            ray_address=args.ray_address,
            on_result=save,
        )
    except ConfigError as err:  # e.g. a Ray cluster that refused this client's token
        print(f"error: {err}", file=sys.stderr)
        raise SystemExit(2) from None
    print(f"wrote {manifest_path}", file=sys.stderr)


def _probe_or_exit(address: str | None) -> None:
    """Exit 2 with one line if no Ray cluster can answer at ``address`` (checked at once)."""
    try:
        probe_ray_address(address)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        raise SystemExit(2) from None


if __name__ == "__main__":
    main()
