"""The trained RL models of a comparison: ``models/manifest.json`` and the seeds they used.

``scripts/train_baselines.py`` writes one record per model (algorithm, env, training seed,
steps, wall time, the model's path relative to the folder). :func:`rl_specs` turns the records
of an env into agent specs; :func:`training_seed_ranges` gives the integer env seeds the runs
reset with, so that a comparison can check its evaluation seeds are disjoint from them.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from agents.rl.hyperparameters import EVAL_SEED_OFFSET, run_settings
from bot_env.paths import config_dir
from bot_env.validation import ConfigError, fail


def resolve_models(models: Path) -> Path:
    """An absolute models folder with a ``manifest.json``.

    ``models`` as given if it exists (relative to the current directory), else relative to the
    project root (the folder holding ``configs/``).
    """
    models = Path(models)
    for candidate in (models, config_dir().parent / models):
        if (candidate / "manifest.json").exists():
            return candidate.resolve()
    raise fail(
        "rl.models",
        str(models),
        f"a folder with a manifest.json of trained models (looked in {models.resolve()} and "
        f"{(config_dir().parent / models).resolve()}; scripts/train_baselines.py writes one), "
        "or run without RL (--no-rl)",
    )


def read_manifest(models: Path) -> list[dict]:
    """The records of ``models/manifest.json`` (written by ``scripts/train_baselines.py``)."""
    path = resolve_models(models) / "manifest.json"
    try:
        records = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise ConfigError(f"rl.models: {path} is not valid JSON ({err})") from None
    if not isinstance(records, list):
        raise fail("rl.models manifest", type(records).__name__, "a JSON list of records")
    return records


def rl_specs(models: Path, algos: Sequence[str], env_id: str) -> dict[str, list[dict]]:
    """For each algorithm, its trained models for ``env_id``.

    Each is a record with ``label``, ``spec`` (``ALGO:PATH`` for
    :func:`agents.registry.make_agent`), ``train_seed``, ``timesteps``, ``wall_time_s`` and
    ``curve`` (its learning-curve CSV).
    """
    models = resolve_models(models)
    manifest = read_manifest(models)
    out: dict[str, list[dict]] = {}
    for algo in algos:
        recs = sorted(
            (r for r in manifest if r.get("algo") == algo and r.get("env") == env_id),
            key=lambda r: r["seed"],
        )
        if not recs:
            raise fail(
                "rl.algos",
                algo,
                f"an algorithm with models for {env_id} in {Path(models) / 'manifest.json'}",
            )
        out[algo] = [
            {
                "label": f"{algo}[{r['seed']}]",
                "spec": f"{algo}:{Path(models) / r['model']}",
                "train_seed": int(r["seed"]),
                "timesteps": int(r["timesteps"]),
                "wall_time_s": float(r["wall_time_s"]),
                "curve": str(Path(models) / Path(r["model"]).with_suffix(""))
                + ".learning_curve.csv",
            }
            for r in recs
        ]
    return out


def training_seed_ranges(rl_info: dict[str, dict[str, list[dict]]]) -> list[tuple[int, int]]:
    """Integer env seeds the RL runs reset with, as inclusive ranges.

    ``[s, s + n_envs)`` for the training envs and ``EVAL_SEED_OFFSET + s`` for their evaluation
    env (later resets continue the generators and use no integer seed).
    """
    ranges = []
    for env_id, by_algo in rl_info.items():
        for algo, models in by_algo.items():
            n_envs = run_settings(algo, env_id).n_envs
            for m in models:
                s = m["train_seed"]
                ranges += [(s, s + n_envs - 1), (EVAL_SEED_OFFSET + s, EVAL_SEED_OFFSET + s)]
    return ranges
