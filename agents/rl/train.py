"""``bot train``: one training run of an RL baseline into a new run folder.

``runs/<algo>/<env>/<seed>[_<k>]/`` (:func:`new_run_dir`: never reused) holds the files
docs/rl.md lists; ``run.json`` is written when the run starts and completed when it ends.
Training goes through SB3's own machinery, extended only to read each evaluation step's cost
(:mod:`~agents.rl.training_callbacks`). Torch runs with one thread: on 2 cores the default
of 2 threads made small-network PPO several times slower.
"""

from __future__ import annotations

import importlib.util
import json
import re
import sys
import time
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import yaml

from agents.rl.algorithms import algo_class, check_algo, library_versions
from agents.rl.hyperparameters import (
    BOT_TRAIN_SECTION,
    EVAL_SEED_OFFSET,
    RunSettings,
    bot_train_section,
    check_hyperparameters,
    hyperparameter_file,
    load_hyperparameters,
    policy_kwargs,
    split_run_settings,
    zoo_entry,
)
from agents.rl.training_callbacks import CURVE_FIELDS, training_callbacks
from agents.rl.training_envs import (
    INFEASIBLE_WARNING,
    check_env_kwargs,
    evaluation_env,
    normalized_training_env,
    training_env_kwargs,
    training_vec_env,
)
from agents.rl.training_models import continued_model, make_model, training_steps
from bot_env.validation import as_int, fail

__all__ = ["LOG_INTERVALS", "train"]

#: SB3's default ``log_interval`` except DQN's: 4 episodes would print a table every 160 steps
LOG_INTERVALS = {"dqn": 100}
_RUN_ID = re.compile(r"(\d+)(?:_(\d+))?")


@dataclass(frozen=True)
class _Run:
    """A run's options resolved and checked (:func:`_resolve`), before anything is written.

    ``loaded``: the hyperparameter entry with the overrides, from the file ``source``;
    ``env_kwargs``: the user's scenario overrides (the entry's, then the caller's).
    """

    algo: str
    env_id: str
    seed: int
    parent: Path | None
    source: str
    loaded: dict[str, Any]
    settings: RunSettings
    params: dict[str, Any]
    steps: int
    env_kwargs: dict[str, Any]
    tb_dir: str | None
    progress: bool
    log_interval: int | None
    verbose: int


def _check_parent(path: Path, algo: str, env_id: str) -> Any:
    """The run record of a model to continue; its algorithm and env must be this run's."""
    from agents.rl.run_records import model_run_record

    if not path.is_file():
        raise fail("trained-agent", str(path), "an existing model .zip (model.zip of a run)")
    record = model_run_record(path)
    if record is not None:
        if record.algo != algo:
            raise fail("trained-agent", str(path), f"a {algo} model (it is {record.algo})")
        if record.env != env_id:
            raise fail("trained-agent", str(path), f"a model of {env_id} (it is of {record.env})")
    return record


def _silent_defaults(entry: dict[str, Any], source: str, verbose: int) -> None:
    """Say where an entry relies on a default that differs from rl-zoo3's."""
    if verbose < 1:
        return
    for key, ours, zoos in (("n_envs", 8, 1), ("normalize", True, False)):
        if key not in entry:
            print(f"note: {source} sets no {key}: bot train uses {ours} (rl-zoo3: {zoos})")


def train(
    algo: str,
    env_id: str,
    timesteps: int | None = None,
    seed: int | None = 0,
    out_root: str | Path = "runs",
    config_path: str | Path | None = None,
    progress: bool = True,
    env_kwargs: dict[str, Any] | None = None,
    command: str | None = None,
    overrides: dict[str, Any] | None = None,
    *,
    hyperparams: dict[str, Any] | None = None,
    verbose: int = 0,
    save_freq: int = -1,
    tensorboard_log: str | Path | bool | None = True,
    trained_agent: str | Path | None = None,
    log_interval: int | None = None,
) -> Path:
    """Train one RL baseline into a new run folder; returns it (see the module docstring).

    Parameters
    ----------
    algo : str
        One of :data:`~agents.rl.algorithms.ALGOS`.
    env_id : str
        A registered env id.
    timesteps : int or None
        Training steps, rounded up to whole rollouts
        (:func:`~agents.rl.training_models.training_steps`); None: the entry's ``n_timesteps``.
    seed : int or None
        Training envs reset with ``seed .. seed + n_envs - 1``, the evaluation env with
        ``EVAL_SEED_OFFSET + seed``; None: 0, or the seed of the run of ``trained_agent``.
    out_root : str or Path
        Root of the run folders (:func:`new_run_dir`).
    config_path : str or Path or None
        Hyperparameter file (default: ``configs/agents/<algo>.yaml``; with ``trained_agent``,
        the hyperparameters it was trained with, from its run record or its manifest record,
        :func:`~agents.rl.continuation.continued_entry`: given, it wins over them).
    progress : bool
        SB3's progress bar (``progress_bar=True``; it needs ``rich``).
    env_kwargs : dict or None
        Scenario overrides, over the entry's ``env_kwargs``.
    command : str or None
        Recorded in ``run.json`` (default: this process's command line; pass it when the run
        executes in a worker, whose own command line means nothing).
    overrides : dict or None
        Update the entry (run settings such as ``vec``, ``n_envs``, ``eval_freq``,
        ``eval_episodes`` included) before anything is built.
    hyperparams : dict or None
        Update the entry after ``overrides``, named ``--hyperparams`` in error messages.
    verbose : int
        0: quiet; 1: SB3's logger on stdout (rewards, losses, fps) and a line per evaluation;
        2: SB3's debug output too.
    save_freq : int
        A checkpoint every ``save_freq`` steps (<= 0: none).
    tensorboard_log : str, Path, bool or None
        True: TensorBoard logs in the run's ``tb/``; a folder: there; False/None/``""``: none.
    trained_agent : str or Path or None
        A model to continue training (with its own VecNormalize statistics and the
        hyperparameters and run settings it was trained with, or ``config_path``'s; one line
        says which); the new run counts its steps from the model's.
    log_interval : int or None
        SB3's ``log_interval`` (None: :data:`LOG_INTERVALS`, else SB3's default).

    Raises
    ------
    ConfigError
        One line naming the option, file or key, before any env is built or file written.
    """
    import torch

    algo = check_algo(algo)  # rl-zoo3's ppo_lstm, ppo_mask: ours
    torch.set_num_threads(1)
    run = _resolve(
        algo,
        env_id,
        timesteps,
        seed,
        config_path,
        progress,
        env_kwargs,
        overrides,
        hyperparams,
        verbose,
        tensorboard_log,
        trained_agent,
        log_interval,
    )
    run_dir = new_run_dir(out_root, algo, env_id, run.seed)
    kwargs = training_env_kwargs(env_id, run.env_kwargs)
    settings = replace(run.settings, env_kwargs=dict(run.env_kwargs))
    info = _start_run_files(run, run_dir, settings, kwargs, command, save_freq)
    model, venv, eval_env, callbacks, tb_name = _model_and_envs(
        run, settings, kwargs, run_dir, save_freq
    )
    start = int(model.num_timesteps)
    wall, interrupted = _learn(run, model, callbacks, tb_name)
    _finish(run_dir, settings, model, venv, eval_env, info, start, wall, interrupted)
    return run_dir


def _resolve(
    algo: str,
    env_id: str,
    timesteps: int | None,
    seed: int | None,
    config_path: str | Path | None,
    progress: bool,
    env_kwargs: dict[str, Any] | None,
    overrides: dict[str, Any] | None,
    hyperparams: dict[str, Any] | None,
    verbose: int,
    tensorboard_log: str | Path | bool | None,
    trained_agent: str | Path | None,
    log_interval: int | None,
) -> _Run:
    """:func:`train`'s options resolved and checked, before any env is built or file written."""
    parent = Path(trained_agent) if trained_agent else None
    seed, source, loaded = _entry(algo, env_id, parent, seed, config_path, verbose)
    cli = dict(hyperparams or {})
    loaded = {**loaded, **(overrides or {}), **cli}
    settings, params = split_run_settings(algo, loaded)
    # names and types against the constructors, before any env is built or file written
    check_hyperparameters(algo, settings, params, source, overrides=cli.keys())
    steps = timesteps if timesteps is not None else settings.n_timesteps
    if steps is None:
        allowed = f"-n/--n-timesteps N, or n_timesteps in the entry of {env_id} in {source}"
        raise fail("n-timesteps", None, allowed)
    steps = as_int(steps, "n-timesteps", ge=1)
    user_env_kwargs = {**settings.env_kwargs, **(env_kwargs or {})}
    check_env_kwargs(env_id, user_env_kwargs)
    tb_dir = _tensorboard_dir(tensorboard_log)
    progress = progress and _progress_bar_available()
    if log_interval is None:
        log_interval = LOG_INTERVALS.get(algo)
    return _Run(
        algo=algo,
        env_id=env_id,
        seed=seed,
        parent=parent,
        source=source,
        loaded=loaded,
        settings=settings,
        params=params,
        steps=steps,
        env_kwargs=user_env_kwargs,
        tb_dir=tb_dir,
        progress=progress,
        log_interval=log_interval,
        verbose=verbose,
    )


def _entry(
    algo: str,
    env_id: str,
    parent: Path | None,
    seed: int | None,
    config_path: str | Path | None,
    verbose: int,
) -> tuple[int, str, dict[str, Any]]:
    """The run's seed, hyperparameter file and entry (the continued run's, else the file's)."""
    from agents.rl.continuation import continued_entry

    algo_class(algo)  # an unknown algorithm fails before anything is written
    record = _check_parent(parent, algo, env_id) if parent is not None else None
    if seed is None:
        seed = record.seed if record is not None else 0
    seed = as_int(seed, "seed", ge=0)
    if parent is not None:  # what it was trained with, or --config: said in one line
        entry, source, line = continued_entry(parent, algo, env_id, config_path)
        print(line)
    else:
        entry = load_hyperparameters(algo, env_id, config_path)
        source = str(hyperparameter_file(algo, config_path))
        if verbose >= 1:
            print(f"hyperparameters: the entry of {env_id} (else default) in {source}")
    _silent_defaults(entry, source, verbose)
    return seed, source, entry


def _start_run_files(
    run: _Run,
    run_dir: Path,
    settings: RunSettings,
    kwargs: dict[str, Any],
    command: str | None,
    save_freq: int,
) -> dict[str, Any]:
    """Write the run's ``config.yaml``, its learning curve's header and ``run.json`` (returned)."""
    config = {
        run.env_id: zoo_entry(settings, run.params, run.steps, run.loaded.get("normalize")),
        BOT_TRAIN_SECTION: bot_train_section(run.env_id, settings),
    }
    text = _config_header(run.source) + yaml.safe_dump(config, sort_keys=False)
    (run_dir / "config.yaml").write_text(text)
    (run_dir / "learning_curve.csv").write_text(",".join(CURVE_FIELDS) + "\n")
    info: dict[str, Any] = {
        "command": command if command is not None else " ".join(sys.argv),
        "algo": run.algo,
        "env": run.env_id,
        "env_kwargs": kwargs,
        "seed": run.seed,
        "n_envs": settings.n_envs,
        "normalize": settings.normalize,
        "options": {
            "vec": settings.vec,
            "eval_freq": settings.eval_freq,
            "eval_episodes": settings.eval_episodes,
            "save_freq": save_freq,
            "hyperparameters": run.source,
        },
        "trained_agent": str(run.parent) if run.parent else None,
        "timesteps_requested": run.steps,
        "finished": False,
        "versions": library_versions(),
    }
    _write_json(run_dir / "run.json", info)
    return info


def _model_and_envs(
    run: _Run, settings: RunSettings, kwargs: dict[str, Any], run_dir: Path, save_freq: int
) -> tuple[Any, Any, Any, list[Any], str]:
    """The run's model (new, or continued), its envs, callbacks and TensorBoard run name."""
    algo, env_id, seed, params, verbose = run.algo, run.env_id, run.seed, run.params, run.verbose
    gamma = float(params.get("gamma", 0.99))
    tb_dir = run.tb_dir
    tb = None if tb_dir is None else str(run_dir / "tb" if tb_dir == "run" else tb_dir)
    # SB3 logs into <tb>/<name>_<k>: the algorithm in the run's tb/, else the run named
    tb_name = algo_class(algo).__name__
    if tb_dir not in (None, "run"):
        tb_name = f"{algo}_{env_id.replace('/', '_')}_{run_dir.name}"
    if run.parent is None:
        venv = normalized_training_env(env_id, seed, settings, kwargs, gamma)
        pk = policy_kwargs(params.get("policy_kwargs"))
        model = make_model(algo, venv, seed, settings, params, pk, tb, verbose)
    else:
        raw = training_vec_env(env_id, seed, settings, kwargs)
        model, venv = continued_model(algo, run.parent, raw, settings, params, seed, tb, verbose)
    eval_env = evaluation_env(env_id, seed, settings, kwargs)
    callbacks = training_callbacks(
        algo, eval_env, settings, run_dir, save_freq, verbose, seed + EVAL_SEED_OFFSET
    )
    return model, venv, eval_env, callbacks, tb_name


def _learn(run: _Run, model: Any, callbacks: list[Any], tb_name: str) -> tuple[float, bool]:
    """Train ``model`` for the run's steps (whole rollouts): ``(wall time, interrupted)``."""
    algo, steps, verbose = run.algo, run.steps, run.verbose
    total = training_steps(model, steps)
    if verbose >= 1 and total != steps:
        print(f"{algo} trains whole rollouts: {total} steps for the {steps} asked")
    learn_kwargs: dict[str, Any] = {"log_interval": run.log_interval} if run.log_interval else {}
    if verbose >= 1 and algo != "maskable_ppo":
        print(
            f"note: {algo} has no action masks: the env replaces an infeasible action by the "
            "nearest feasible move (info['action_replaced']; its warnings are off while training)"
        )
    t0 = time.perf_counter()
    interrupted = False
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=INFEASIBLE_WARNING, category=RuntimeWarning)
            model.learn(
                total_timesteps=total,
                callback=callbacks,
                progress_bar=run.progress,
                reset_num_timesteps=run.parent is None,
                tb_log_name=tb_name,
                **learn_kwargs,
            )
    except KeyboardInterrupt:  # as rl-zoo3: keep what was trained
        interrupted = True
    return time.perf_counter() - t0, interrupted


def _finish(
    run_dir: Path,
    settings: RunSettings,
    model: Any,
    venv: Any,
    eval_env: Any,
    info: dict[str, Any],
    start: int,
    wall: float,
    interrupted: bool,
) -> None:
    """Save the model (and its statistics), close the envs and complete ``run.json``."""
    model.save(run_dir / "model.zip")
    if settings.normalize:
        venv.save(str(run_dir / "vecnormalize.pkl"))
    venv.close()
    eval_env.close()
    info.update(
        timesteps=int(model.num_timesteps) - start,
        total_timesteps=int(model.num_timesteps),
        wall_time_s=wall,
        finished=not interrupted,
    )
    _write_json(run_dir / "run.json", info)
    if interrupted:
        print(f"interrupted after {info['timesteps']} steps; saved the model so far")


def _tensorboard_dir(value: str | Path | bool | None) -> str | None:
    """``"run"`` (the run's ``tb/``), a folder, or None; tensorboard must be installed."""
    if value is None or value is False or value == "":
        return None
    if not importlib.util.find_spec("tensorboard"):
        raise fail(
            "tensorboard-log",
            "on" if value is True else str(value),
            "an install with tensorboard (pip install 'bot_env[rl]'), or --tensorboard-log '' "
            "for no TensorBoard logs",
        )
    return "run" if value is True else str(value)


def _progress_bar_available() -> bool:
    """Whether SB3's progress bar can run (it needs tqdm and rich); says so when it cannot."""
    if importlib.util.find_spec("rich") and importlib.util.find_spec("tqdm"):
        return True
    warnings.warn(
        "no progress bar: SB3's needs rich (pip install rich)", RuntimeWarning, stacklevel=3
    )
    return False


def _config_header(source: str) -> str:
    return (
        "# The hyperparameters of this run (bot train), as an rl-zoo3 entry: train again with\n"
        "# bot train --config <this file>, or rl-zoo3's -conf <this file> (bot_train: bot train's\n"
        "# own options, which rl-zoo3 takes on its command line and never reads here).\n"
        f"# From {source}, with the command line of run.json.\n"
    )


def _write_json(path: Path, info: dict[str, Any]) -> None:
    path.write_text(json.dumps(info, indent=2) + "\n")


def new_run_dir(out_root: str | Path, algo: str, env_id: str, seed: int) -> Path:
    """A new, empty run folder for ``seed``: never one a run already has.

    ``<seed>/`` for the seed's first run, then one more than the largest ``<seed>_<k>/`` taken.
    Created here (``mkdir`` without ``exist_ok``), so two runs started at once never share one.
    """
    parent = Path(out_root) / algo / env_id.replace("/", "_")  # the folder of a run's seeds
    parent.mkdir(parents=True, exist_ok=True)
    while True:
        taken = [0]
        for p in parent.iterdir():
            m = _RUN_ID.fullmatch(p.name)
            if m and int(m.group(1)) == seed:
                taken.append(int(m.group(2) or 1))
        k = max(taken) + 1
        path = parent / (str(seed) if k == 1 else f"{seed}_{k}")
        try:
            path.mkdir()
        except FileExistsError:  # another run took it: look again
            continue
        return path
