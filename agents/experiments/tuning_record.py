"""The record files of a tuning study (:mod:`agents.experiments.tuning`), written atomically."""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path
from typing import Any

import optuna
import yaml
from optuna.trial import FrozenTrial, TrialState

from agents.experiments.tuning_config import COMPARISON_SEEDS, StudyConfig, shown_storage
from agents.experiments.tuning_space import space_json
from agents.rl.algorithms import library_versions
from agents.rl.hyperparameters import RUN_DEFAULTS

#: ``study.json``'s ``determinism``
DETERMINISM = (
    "one worker: a function of the settings (seeded TPE, seeded training on one torch "
    "thread, fixed evaluation episodes); a resumed study differs from an uninterrupted "
    "one by the sampler seed of the new session; workers > 1 are not deterministic"
)


def finished_trials(study: optuna.Study) -> list[FrozenTrial]:
    """The study's complete and pruned trials."""
    return study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.PRUNED))


def best_trial(study: optuna.Study) -> FrozenTrial | None:
    """The complete trial of lowest cost (the first of equals), or None."""
    done = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    return min(done, key=lambda t: (t.value, t.number)) if done else None


def versions() -> dict[str, str]:
    """:func:`~agents.rl.algorithms.library_versions` plus Optuna's."""
    return {**library_versions(), "optuna": optuna.__version__}


def _atomic_write(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file (workers may write at once)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def trial_rows(study: optuna.Study) -> list[dict[str, Any]]:
    """One row per trial for ``trials.csv``."""
    trials = study.get_trials(deepcopy=False)
    points = sorted({s for t in trials for s in t.intermediate_values})
    rows = []
    for t in trials:
        hp = dict(t.user_attrs.get("hyperparameters", {}))
        pk = hp.pop("policy_kwargs", {}) or {}
        sampled = {k: v for k, v in hp.items() if k not in ("vec", "n_envs")}
        row: dict[str, Any] = {
            "number": t.number,
            "state": t.state.name,
            "value": "" if t.value is None else t.value,
            "wall_time_s": "" if t.duration is None else round(t.duration.total_seconds(), 3),
            "steps": t.user_attrs.get("steps", ""),
            "datetime_start": t.datetime_start.isoformat(timespec="seconds")
            if t.datetime_start
            else "",
            **sampled,
            "net_arch": "x".join(str(n) for n in pk.get("net_arch", [])),
            "activation_fn": pk.get("activation_fn", ""),
            "error": t.user_attrs.get("error", ""),
            "enqueued_from": t.user_attrs.get("enqueued_from", ""),
            "params": json.dumps(t.params, sort_keys=True),
        }
        for s in points:
            row[f"cost@{s}"] = t.intermediate_values.get(s, "")
        rows.append(row)
    return rows


def write_record(study: optuna.Study, cfg: StudyConfig) -> None:
    """Write ``trials.csv``, ``best.yaml`` (when a trial is complete) and ``study.json``."""
    folder = cfg.study_dir
    rows = trial_rows(study)
    fields: list[str] = []
    for row in rows:
        fields += [k for k in row if k not in fields]
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=fields or ["number"], lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    _atomic_write(folder / "trials.csv", text.getvalue())
    best = best_trial(study)
    if best is not None:
        _atomic_write(folder / "best.yaml", best_yaml(study, cfg, best))
    _atomic_write(folder / "study.json", json.dumps(study_summary(study, cfg), indent=2) + "\n")


def best_yaml(study: optuna.Study, cfg: StudyConfig, best: FrozenTrial) -> str:
    """The best trial's entry, keyed by the env id, with a comment on where it comes from."""
    n = {s: len(study.get_trials(deepcopy=False, states=(s,))) for s in TrialState}
    seeds = cfg.eval_seeds
    header = (
        f"# Tuned {cfg.algo} hyperparameters for {cfg.env_id}: trial {best.number} of the\n"
        f"# Optuna study {cfg.study_name!r} (study.db next to this file):\n"
        f"# {n[TrialState.COMPLETE]} complete and {n[TrialState.PRUNED]} pruned trials of "
        f"{cfg.timesteps} training steps, seed {cfg.seed}.\n"
        f"# Held-out mean cost of the final policy: {best.value:.3f} dB/step over "
        f"{len(seeds)} episodes\n# (seeds {seeds[0]}-{seeds[-1]}).\n"
        f"# Use: bot train --algo {cfg.algo} --env {cfg.env_id} --config <this file> ...\n"
    )
    entry = dict(best.user_attrs["hyperparameters"])
    run_keys = [k for k in RUN_DEFAULTS if k in entry]
    ordered = {k: entry[k] for k in run_keys}
    ordered.update({k: v for k, v in entry.items() if k not in run_keys and k != "policy_kwargs"})
    if "policy_kwargs" in entry:
        ordered["policy_kwargs"] = entry["policy_kwargs"]
    body = yaml.safe_dump({cfg.env_id: ordered}, sort_keys=False, default_flow_style=None)
    return header + body


def study_summary(study: optuna.Study, cfg: StudyConfig) -> dict[str, Any]:
    """The content of ``study.json`` (budget, sampler, pruner, seeds, sessions, best)."""
    trials = study.get_trials(deepcopy=False)
    counts = {s.name.lower(): sum(t.state == s for t in trials) for s in TrialState}
    sessions = study.user_attrs.get("sessions", [])
    best = best_trial(study)
    settings = study.user_attrs.get("settings", {})
    return {
        "study_name": cfg.study_name,
        "storage": shown_storage(cfg.storage),
        "algo": cfg.algo,
        "env": cfg.env_id,
        "env_kwargs": cfg.env_kwargs,
        "objective": (
            "minimise the held-out mean cost per step (dB) of the final policy (deterministic "
            f"actions) after timesteps_per_trial training steps, over {cfg.eval_episodes} fixed "
            "episodes (the same for every trial and evaluation point)"
        ),
        "budget": _budget(cfg),
        "seeds": _seeds(cfg),
        "sampler": {
            "name": "TPESampler",
            "n_startup_trials": cfg.sampler_startup_trials,
            "multivariate": True,
        },
        "pruner": _pruner_settings(cfg),
        "search_space": settings.get("search_space", space_json(cfg.algo, cfg.timesteps)),
        "base_hyperparameters": settings.get("base_hyperparameters"),
        "trials": counts,
        "best": None
        if best is None
        else {
            "number": best.number,
            "value": best.value,
            "hyperparameters": best.user_attrs.get("hyperparameters"),
        },
        "wall_time_s": {
            "trials_sum": sum(t.duration.total_seconds() for t in trials if t.duration),
            "sessions_sum": sum(s.get("wall_time_s") or 0.0 for s in sessions),
        },
        "sessions": sessions,
        "versions": versions(),
        "determinism": DETERMINISM,
        "files": {"trials": "trials.csv", "best": "best.yaml"},
    }


def _budget(cfg: StudyConfig) -> dict[str, Any]:
    """``study.json``'s ``budget``: trials, steps, envs and the evaluation points."""
    points = [k * cfg.eval_every for k in range(1, cfg.timesteps // cfg.eval_every + 1)]
    points = [p for p in points if p < cfg.timesteps] + [cfg.timesteps]
    return {
        "trials": cfg.trials,
        "timesteps_per_trial": cfg.timesteps,
        "n_envs": cfg.n_envs,
        "vec": "native",
        "eval_every": cfg.eval_every,
        "eval_points": points,
        "eval_episodes": cfg.eval_episodes,
    }


def _seeds(cfg: StudyConfig) -> dict[str, Any]:
    """``study.json``'s ``seeds``: the study's, the training and evaluation ranges, the excluded."""
    return {
        "study": cfg.seed,
        "training": [cfg.seed, cfg.seed + cfg.n_envs - 1],
        "evaluation": [cfg.eval_seeds[0], cfg.eval_seeds[-1]],
        "excluded": [COMPARISON_SEEDS[0], COMPARISON_SEEDS[-1]],
        "sampler": "per session and worker: SeedSequence([seed, trials before, worker])",
    }


def _pruner_settings(cfg: StudyConfig) -> dict[str, Any]:
    """``study.json``'s ``pruner``: Optuna's pruner and its settings."""
    if cfg.pruner == "none":
        return {"name": "NopPruner"}
    return {
        "name": "MedianPruner",
        "n_startup_trials": cfg.pruner_startup_trials,
        "n_warmup_steps": cfg.pruner_warmup_steps,
        "interval_steps": 1,
    }
