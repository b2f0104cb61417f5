"""The trained RL models of a comparison: ``models/manifest.json`` and the seeds they used.

:func:`rl_specs` turns an env's records (written by ``scripts/train_baselines.py``) into agent
specs; :func:`training_seed_ranges` gives the env seeds the evaluation seeds must avoid.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from agents.rl.algorithms import variant_algo
from agents.rl.hyperparameters import EVAL_SEED_OFFSET, run_settings
from agents.rl.run_records import read_manifest_records, record_n_envs
from bot_env.paths import config_dir
from bot_env.validation import fail


def seed_ranges(train_seed: int, n_envs: int) -> list[tuple[int, int]]:
    """Integer env seeds one RL run resets with, as inclusive ranges.

    ``[s, s + n_envs - 1]`` for its training envs and ``EVAL_SEED_OFFSET + s`` for its
    evaluation env (later resets continue the generators and use no integer seed).
    """
    s = int(train_seed)
    return [(s, s + int(n_envs) - 1), (EVAL_SEED_OFFSET + s, EVAL_SEED_OFFSET + s)]


def seed_overlaps(ranges: Sequence[tuple[int, int]], lo: int, hi: int) -> list[tuple[int, int]]:
    """The ranges of ``ranges`` that meet the seeds ``lo .. hi`` (inclusive), sorted, unique.

    ``bot compare``'s fairness statement warns of them, ``bot eval`` refuses them.
    """
    return sorted({(a, b) for a, b in ranges if a <= hi and lo <= b})


def resolve_models(models: Path) -> Path:
    """``models`` with its ``manifest.json``, resolved (from the cwd, else the project root)."""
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


def rl_specs(models: Path, algos: Sequence[str], env_id: str) -> dict[str, list[dict]]:
    """For each algorithm or variant name, its trained models for ``env_id``.

    A record belongs to its ``name`` (a variant of :data:`~agents.rl.algorithms.RL_VARIANTS`,
    e.g. ``maskable_ppo_planner``), else to its ``algo``. Each model is a dict with ``label``
    (``NAME[seed]``), ``spec`` (``ALGO:PATH`` for :func:`agents.registry.make_agent`),
    ``train_seed``, ``n_envs``, ``timesteps``, ``wall_time_s``, ``curve`` (its learning-curve
    CSV) and ``continued_from`` (the step a ``--extend`` run continued from, else None).

    Raises
    ------
    ConfigError
        Naming ``rl.algos`` for a name that is neither an algorithm nor a variant, or that
        has no models for ``env_id`` in the manifest.
    """
    for name in algos:
        variant_algo(name, "rl.algos")
    models = resolve_models(models)
    manifest = read_manifest_records(models / "manifest.json")
    out: dict[str, list[dict]] = {}
    for name in algos:
        recs = sorted(
            (r for r in manifest if r.get("name", r["algo"]) == name and r["env"] == env_id),
            key=lambda r: r["seed"],
        )
        if not recs:
            raise fail(
                "rl.algos",
                name,
                f"an algorithm with models for {env_id} in {Path(models) / 'manifest.json'}",
            )
        out[name] = [
            {
                "label": f"{name}[{r['seed']}]",
                "spec": f"{r['algo']}:{Path(models) / r['model']}",
                "train_seed": int(r["seed"]),
                "n_envs": record_n_envs(r),
                "timesteps": int(r["timesteps"]),
                "wall_time_s": float(r["wall_time_s"]),
                "curve": str(Path(models) / Path(r["model"]).with_suffix(""))
                + ".learning_curve.csv",
                "continued_from": (r.get("extended_from") or {}).get("timesteps"),
            }
            for r in recs
        ]
    return out


def training_seed_ranges(rl_info: dict[str, dict[str, list[dict]]]) -> list[tuple[int, int]]:
    """:func:`seed_ranges` of every model of ``rl_info`` (``n_envs``: the record's or the file)."""
    ranges = []
    for env_id, by_algo in rl_info.items():
        for algo, models in by_algo.items():
            for m in models:
                n_envs = m.get("n_envs") or run_settings(variant_algo(algo)[0], env_id).n_envs
                ranges += seed_ranges(m["train_seed"], n_envs)
    return ranges
