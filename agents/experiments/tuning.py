"""Hyperparameter tuning of an RL baseline with Optuna, in the manner of rl-zoo3 (docs/rl.md).

``run_study(StudyConfig(algo="maskable_ppo", env_id="bot_env/Scenario1-v0", trials=30,
timesteps=300_000))`` (or ``python scripts/tune_rl.py ...``) opens or resumes the study and
runs its trials: its settings are :mod:`~agents.experiments.tuning_config`, its search space
:mod:`~agents.experiments.tuning_space`, a trial :mod:`~agents.experiments.tuning_trial` and
its record files :mod:`~agents.experiments.tuning_record`.
"""

from __future__ import annotations

import json
import sys
import time
import warnings
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
import optuna
from optuna.trial import FrozenTrial, TrialState

from agents.experiments.tuning_config import StudyConfig, shown_storage
from agents.experiments.tuning_record import best_trial, finished_trials, versions, write_record
from agents.experiments.tuning_space import in_distribution, search_space, space_json
from agents.experiments.tuning_trial import objective
from agents.rl.hyperparameters import load_hyperparameters, split_run_settings
from bot_env.validation import ConfigError, fail

__all__ = [
    "GRACE_S",
    "HEARTBEAT_S",
    "enqueue_best_of",
    "progress_line",
    "run_study",
    "sampler_seed",
]

#: Optuna's heartbeat: a trial whose process died is failed after ``grace`` seconds
HEARTBEAT_S, GRACE_S = 60, 180


def _storage(cfg: StudyConfig) -> optuna.storages.RDBStorage:
    """The study's storage (``cfg.storage_url``), with Optuna's heartbeat.

    A trial whose process died becomes FAIL; a database that cannot be reached is a one-line
    ConfigError.
    """
    from sqlalchemy.exc import SQLAlchemyError

    cfg.study_dir.mkdir(parents=True, exist_ok=True)
    url = cfg.storage_url
    sqlite = url.startswith("sqlite:")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        try:
            return optuna.storages.RDBStorage(
                url,
                engine_kwargs={"connect_args": {"timeout": 60}} if sqlite else None,
                heartbeat_interval=HEARTBEAT_S,
                grace_period=GRACE_S,
            )
        except SQLAlchemyError as err:
            message = " ".join(str(err).split())[:200]
            raise fail(
                "--storage",
                shown_storage(cfg.storage),
                f"a database this machine can reach and write ({message})",
            ) from None


def sampler_seed(seed: int, trials_before: int, worker: int) -> int:
    """A session's TPE seed from the study seed, the trials before it and the worker."""
    return int(np.random.SeedSequence([seed, trials_before, worker]).generate_state(1)[0])


def _pruner(cfg: StudyConfig) -> optuna.pruners.BasePruner:
    if cfg.pruner == "none":
        return optuna.pruners.NopPruner()
    return optuna.pruners.MedianPruner(
        n_startup_trials=cfg.pruner_startup_trials,
        n_warmup_steps=int(cfg.pruner_warmup_steps or 0),
        interval_steps=1,
    )


def _open_study(cfg: StudyConfig, seed: int) -> optuna.Study:
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(
        seed=seed, n_startup_trials=cfg.sampler_startup_trials, multivariate=True
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return optuna.create_study(
            study_name=cfg.study_name,
            storage=_storage(cfg),
            sampler=sampler,
            pruner=_pruner(cfg),
            direction="minimize",
            load_if_exists=True,
        )


def progress_line(study: optuna.Study, trial: FrozenTrial, target: int) -> str:
    """One line per finished trial: number, state and value, best so far, wall time."""
    wall = trial.duration.total_seconds() if trial.duration else float("nan")
    if trial.state == TrialState.COMPLETE:
        what = f"{trial.value:.3f} dB/step"
    elif trial.state == TrialState.PRUNED:
        err = trial.user_attrs.get("error")
        if err or trial.value is None:
            what = f"pruned ({(err or 'no evaluation')[:80]})"
        else:
            what = f"pruned at {trial.last_step} steps ({trial.value:.3f} dB/step)"
    else:
        what = trial.state.name.lower()
    best = best_trial(study)
    best_s = f"{best.value:.3f} (trial {best.number})" if best else "none yet"
    return (
        f"trial {trial.number}: {what} | best {best_s} | {wall:.1f} s | "
        f"{len(finished_trials(study))}/{target} finished"
    )


def _optimize(cfg: StudyConfig, base: dict[str, Any], n_trials: int, seed: int) -> None:
    """Run ``n_trials`` trials in this process (one worker)."""
    study = _open_study(cfg, seed)

    def after_trial(study: optuna.Study, trial: FrozenTrial) -> None:
        print(progress_line(study, trial, cfg.trials), flush=True)
        write_record(study, cfg)

    study.optimize(
        lambda trial: objective(trial, cfg, base),
        n_trials=n_trials,
        callbacks=[after_trial],
        gc_after_trial=True,
    )


def _worker(cfg: StudyConfig, base: dict[str, Any], n_trials: int, seed: int) -> None:
    """A worker process's share of the trials."""
    import bot_env  # noqa: F401  (registers the env ids in the worker)

    _optimize(cfg, base, n_trials, seed)


def run_study(cfg: StudyConfig, command: str | None = None) -> optuna.Study:
    """Create or resume the study of ``cfg`` and run the trials its budget still lacks.

    Parameters
    ----------
    cfg : StudyConfig
        The settings (validated here).
    command : str or None
        Recorded in ``study.json`` (default: this process's command line).

    Returns
    -------
    optuna.Study
        The study, its record files written.

    Raises
    ------
    ConfigError
        For a bad setting, or settings other than the resumed study's (but ``trials``, ``workers``).
    """
    cfg = cfg.checked()
    base = load_hyperparameters(cfg.algo, cfg.env_id, cfg.config_path)
    split_run_settings(cfg.algo, base)  # a bad run setting in the file fails here, not in a trial
    study = _resumed_study(cfg, base)
    before = len([t for t in study.trials if t.state != TrialState.WAITING])
    for other in cfg.enqueue_best_of:
        enqueue_best_of(study, cfg, Path(other))
    missing = max(0, cfg.trials - len(finished_trials(study)))
    workers = min(cfg.workers, missing) if missing else 1
    shares = [missing // workers + (i < missing % workers) for i in range(workers)]
    seeds = [sampler_seed(cfg.seed, before, i) for i in range(workers)]
    session = {
        "command": command if command is not None else " ".join(sys.argv),
        "started": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "trials_requested": cfg.trials,
        "trials_run": 0,
        "workers": workers,
        "sampler_seeds": seeds,
        "wall_time_s": None,
        "versions": versions(),
    }
    sessions = [*study.user_attrs.get("sessions", []), session]
    study.set_user_attr("sessions", sessions)
    write_record(study, cfg)
    t0 = time.perf_counter()
    try:
        _run_trials(cfg, base, shares, seeds)
    finally:  # also after Ctrl-C: the session's wall time and trials stay on record
        elapsed = time.perf_counter() - t0
        session.update(trials_run=len(study.trials) - before, wall_time_s=elapsed)
        study.set_user_attr("sessions", sessions)
        write_record(study, cfg)
    return study


def _resumed_study(cfg: StudyConfig, base: dict[str, Any]) -> optuna.Study:
    """The study of ``cfg``, new or resumed, its stale trials failed and its settings checked."""
    study = _open_study(cfg, cfg.seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        optuna.storages.fail_stale_trials(study)  # trials of a killed session, after GRACE_S
    _check_resume(study, cfg, base)
    return study


def _run_trials(
    cfg: StudyConfig, base: dict[str, Any], shares: list[int], seeds: list[int]
) -> None:
    """Run ``shares[i]`` trials with sampler seed ``seeds[i]`` on worker ``i`` (none if 0)."""
    from agents.experiments.parallel import run_jobs

    missing, workers = sum(shares), len(shares)
    if missing and workers == 1 and cfg.backend == "local":
        _optimize(cfg, base, missing, seeds[0])
    elif missing:
        jobs = [(cfg, base, n, s) for n, s in zip(shares, seeds, strict=True)]
        run_jobs(_worker, jobs, workers=workers, backend=cfg.backend, ray_address=cfg.ray_address)


def enqueue_best_of(study: optuna.Study, cfg: StudyConfig, other: Path) -> FrozenTrial:
    """Enqueue the best trial of the study in folder ``other`` as ``study``'s next trial; return it.

    Its values are checked against ``cfg``'s search space; enqueued once, with the source in
    the trial's ``enqueued_from`` attribute.

    Raises
    ------
    ConfigError
        ``other`` holds no study record, no complete trial, or values outside the space.
    """
    record = other / "study.json"
    if not record.is_file() or not (other / "study.db").is_file():
        raise fail("--enqueue-best-of", str(other), "a study folder (study.json, study.db)")
    name = json.loads(record.read_text())["study_name"]
    url = f"sqlite:///{(other / 'study.db').resolve()}"
    source = optuna.load_study(study_name=name, storage=url)
    best = best_trial(source)
    if best is None:
        raise fail("--enqueue-best-of", str(other), "a study with a complete trial")
    space = search_space(cfg.algo, cfg.timesteps)
    for key, value in best.params.items():
        dist = space.get(key)
        if dist is None or not in_distribution(dist, value):
            raise fail(
                "--enqueue-best-of",
                f"{other} trial {best.number}: {key}={value!r}",
                f"a study of {cfg.algo} with this search space ({sorted(space)})",
            )
    # once: unless a trial of these values finished, runs or waits (Optuna's skip_if_exists
    # would also count a FAIL trial — one killed with its session — and never retry it)
    alive = (TrialState.COMPLETE, TrialState.PRUNED, TrialState.RUNNING, TrialState.WAITING)
    tried = study.get_trials(deepcopy=False, states=alive)  # a waiting trial's: fixed_params
    if not any(t.system_attrs.get("fixed_params", t.params) == best.params for t in tried):
        study.enqueue_trial(
            best.params,
            user_attrs={"enqueued_from": f"{name} trial {best.number} ({best.value:.3f} dB/step)"},
        )
    return best


def _check_resume(study: optuna.Study, cfg: StudyConfig, base: dict[str, Any]) -> None:
    """Store the fixed settings of a new study, or check them against a resumed one's."""
    fixed = {
        **cfg.fixed_settings(),
        "base_hyperparameters": json.loads(json.dumps(base)),
        "search_space": space_json(cfg.algo, cfg.timesteps),
    }
    stored = study.user_attrs.get("settings")
    if stored is None:
        study.set_user_attr("settings", fixed)
        return
    if stored.get("search_space") != fixed["search_space"] and all(
        stored.get(k) == v for k, v in fixed.items() if k != "search_space"
    ):
        raise ConfigError(
            f"search space: the study in {cfg.study_dir} was run with another search space "
            f"than this code's {cfg.algo} space; allowed: resuming with the same code, or a "
            "new study (another --out or --seed)"
        )
    options = {"env_id": "env", "base_hyperparameters": "config"}
    for key, value in fixed.items():
        if key != "search_space" and stored.get(key) != value:
            option = "--" + options.get(key, key).replace("_", "-")
            raise ConfigError(
                f"{option}: got {value!r}; allowed: {stored.get(key)!r}, the value of the study "
                f"in {cfg.study_dir} (a resumed study keeps its settings; only --trials and "
                "--workers may change; use another --out or --seed for a new study)"
            )
