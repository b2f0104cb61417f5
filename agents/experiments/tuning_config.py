"""The settings of a tuning study (:class:`StudyConfig`, :mod:`agents.experiments.tuning`).

Training and evaluation seeds must avoid the comparison's (:data:`COMPARISON_SEEDS`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from agents.experiments.parallel import check_backend, probe_ray_address
from agents.experiments.tuning_space import MAX_N_ENVS, ROLLOUT_POWS, TUNABLE_ALGOS
from agents.rl.hyperparameters import EVAL_SEED_OFFSET
from bot_env.registration import check_env_id
from bot_env.validation import as_int, fail

#: the pruners of ``--pruner``
PRUNERS = ("median", "none")
#: the comparison's episode seeds (configs/experiments/paper.yaml: seed 5000, 100 episodes);
#: no training or tuning evaluation seed may fall among them
COMPARISON_SEEDS = range(5000, 5100)
#: settings that must match when a study is resumed (``trials`` and ``workers`` may change)
FIXED_SETTINGS = (
    "algo",
    "env_id",
    "seed",
    "timesteps",
    "n_envs",
    "eval_episodes",
    "eval_every",
    "sampler_startup_trials",
    "pruner",
    "pruner_startup_trials",
    "pruner_warmup_steps",
    "env_kwargs",
)


@dataclass(frozen=True)
class StudyConfig:
    """The settings of a study (each field is the option ``--field-name`` of the script).

    Parameters
    ----------
    algo : str
        One of :data:`TUNABLE_ALGOS`.
    env_id : str
        A registered scenario id.
    trials : int
        The budget: finished (complete or pruned) trials the study should hold.
    timesteps : int
        Training steps per trial (>= 1024; PPO may train up to one rollout more).
    seed : int
        Study seed: training seeds ``seed .. seed + n_envs - 1``, evaluation seeds
        ``EVAL_SEED_OFFSET + seed ..``, and the sampler's seed.
    out : str or Path
        Root folder; the study lives in ``<out>/<algo>/<env>/<seed>/``.
    n_envs : int
        Training episodes stepped together: a power of two from 1 to :data:`MAX_N_ENVS`.
    eval_episodes, eval_every : int
        Held-out episodes per evaluation, training steps between two (n_envs..timesteps).
    workers : int
        Processes running trials at once (1: deterministic).
    backend : {"local", "ray"}
        Where the workers run (:mod:`agents.experiments.parallel`): local processes, or Ray
        tasks (a local Ray, or the cluster at ``ray_address``, which needs a ``storage`` URL
        every node reaches).
    ray_address : str or None
        A running Ray cluster to join (``HOST:PORT``), with ``backend="ray"``.
    sampler_startup_trials : int
        Random trials before TPE models the results.
    pruner : {"median", "none"}
    pruner_startup_trials, pruner_warmup_steps : int
        Finished trials before the pruner prunes; no pruning before this many training steps
        (None: ``timesteps // 3``).
    config_path : str, Path or None
        The hyperparameter file the sampled values override (default ``configs/agents``).
    env_kwargs : dict or None
        Scenario overrides for training and evaluation (e.g. ``{"horizon_steps": 5}``).
    enqueue_best_of : sequence of str or Path
        Other studies' folders (same algorithm) whose best trials are this study's next ones.
    storage : str or None
        An SQLAlchemy database URL holding the study (``postgresql://USER@HOST/DB``,
        ``mysql://...``, ``sqlite:////abs/path.db``): workers on several machines that give
        the same URL add trials to one study (docs/cluster.md). None: ``study.db`` (SQLite)
        in :attr:`study_dir`. The record files stay in :attr:`study_dir` on each machine.
    """

    algo: str
    env_id: str
    trials: int
    timesteps: int
    seed: int = 0
    out: str | Path = "runs/tuning"
    n_envs: int = 64
    eval_episodes: int = 50
    eval_every: int = 50_000
    workers: int = 1
    sampler_startup_trials: int = 10
    pruner: str = "median"
    pruner_startup_trials: int = 5
    pruner_warmup_steps: int | None = None
    config_path: str | Path | None = None
    env_kwargs: dict[str, Any] | None = None
    enqueue_best_of: tuple[str | Path, ...] = ()
    storage: str | None = None
    backend: str = "local"
    ray_address: str | None = None

    def checked(self) -> StudyConfig:
        """The config validated (a ConfigError names the option), the warmup steps resolved."""
        if self.algo not in TUNABLE_ALGOS:
            raise fail("--algo", self.algo, f"one of {list(TUNABLE_ALGOS)}")
        check_env_id(self.env_id, "--env")
        as_int(self.trials, "--trials", ge=1)
        timesteps = as_int(self.timesteps, "--timesteps", ge=2 ** ROLLOUT_POWS[0])
        seed = as_int(self.seed, "--seed", ge=0)
        n_envs = as_int(self.n_envs, "--n-envs", ge=1, le=MAX_N_ENVS)
        if n_envs & (n_envs - 1):
            raise fail(
                "--n-envs",
                n_envs,
                f"a power of two from 1 to {MAX_N_ENVS} (rollouts n_steps * n_envs are "
                "powers of two that every sampled batch_size divides)",
            )
        episodes = as_int(self.eval_episodes, "--eval-episodes", ge=1)
        as_int(self.eval_every, "--eval-every", ge=n_envs, le=timesteps)
        as_int(self.workers, "--workers", ge=1)
        as_int(self.sampler_startup_trials, "--sampler-startup-trials", ge=0)
        if self.pruner not in PRUNERS:
            raise fail("--pruner", self.pruner, f"one of {list(PRUNERS)}")
        as_int(self.pruner_startup_trials, "--pruner-startup-trials", ge=0)
        warmup = timesteps // 3 if self.pruner_warmup_steps is None else self.pruner_warmup_steps
        warmup = as_int(warmup, "--warmup-steps", ge=0, le=timesteps)
        if self.config_path is not None and not Path(self.config_path).is_file():
            raise fail("--config", str(self.config_path), "an existing hyperparameter YAML file")
        if self.env_kwargs is not None and not isinstance(self.env_kwargs, dict):
            raise fail("env_kwargs", self.env_kwargs, "a mapping of scenario overrides or None")
        _check_seeds(seed, n_envs, episodes)
        if self.storage is not None:
            check_storage(self.storage)
        check_backend(self.backend, int(self.workers))
        if self.ray_address is not None and self.backend != "ray":
            raise fail("--ray-address", self.ray_address, "only with --backend ray")
        if self.ray_address is not None and self.storage is None:
            raise fail(
                "--storage",
                None,
                "a database URL every node of the cluster reaches (postgresql://...) when the "
                "trials run on a Ray cluster (--ray-address): a study.db on one node is not "
                "shared",
            )
        if self.backend == "ray":
            probe_ray_address(self.ray_address)  # before the study folder is made
        return replace(self, pruner_warmup_steps=warmup)

    @property
    def study_dir(self) -> Path:
        """``<out>/<algo>/<env>/<seed>/``, as ``bot train`` lays out its runs."""
        return Path(self.out) / self.algo / self.env_id.replace("/", "_") / str(self.seed)

    @property
    def storage_url(self) -> str:
        """The study's database URL: :attr:`storage`, or ``study.db`` in :attr:`study_dir`."""
        if self.storage is not None:
            return self.storage
        return f"sqlite:///{(self.study_dir / 'study.db').resolve()}"

    @property
    def study_name(self) -> str:
        """The Optuna study name."""
        return f"{self.algo}:{self.env_id}:seed{self.seed}"

    @property
    def eval_seeds(self) -> list[int]:
        """The held-out episode seeds of every evaluation."""
        first = EVAL_SEED_OFFSET + int(self.seed)
        return list(range(first, first + int(self.eval_episodes)))

    def fixed_settings(self) -> dict[str, Any]:
        """The settings a resumed study must share with the stored one (plain JSON)."""
        return json.loads(json.dumps({k: getattr(self, k) for k in FIXED_SETTINGS}))


def _check_seeds(seed: int, n_envs: int, episodes: int) -> None:
    """Training and evaluation seeds must avoid the comparison's (:data:`COMPARISON_SEEDS`)."""
    lo, hi = COMPARISON_SEEDS[0], COMPARISON_SEEDS[-1]
    for first, count in ((seed, n_envs), (EVAL_SEED_OFFSET + seed, episodes)):
        if first <= hi and first + count - 1 >= lo:
            raise fail(
                "--seed",
                seed,
                f"a seed whose training seeds (seed .. seed + n_envs - 1) and evaluation seeds "
                f"({EVAL_SEED_OFFSET} + seed ..) avoid the comparison's seeds {lo}-{hi}",
            )


#: the databases Optuna's RDB storage runs on (SQLAlchemy dialect names)
STORAGE_DIALECTS = ("sqlite", "postgresql", "mysql")
STORAGE_ALLOWED = (
    "an SQLAlchemy database URL: postgresql://USER[:PASSWORD]@HOST[:PORT]/DB, "
    "mysql://USER@HOST/DB or sqlite:////ABSOLUTE/PATH.db (a file in an existing folder), "
    "with its driver installed; or leave --storage out for <study folder>/study.db"
)


def check_storage(url: str) -> None:
    """Validate ``--storage`` without connecting (a ConfigError in one line).

    The URL must parse, name a database Optuna supports (:data:`STORAGE_DIALECTS`) whose
    Python driver imports here, and, for SQLite, a file (not ``:memory:``) in an existing folder.
    """
    from sqlalchemy import create_engine
    from sqlalchemy.engine import make_url
    from sqlalchemy.exc import ArgumentError, NoSuchModuleError

    if not isinstance(url, str) or not url:
        raise fail("--storage", url, STORAGE_ALLOWED)
    try:
        parsed = make_url(url)
    except ArgumentError:
        raise fail("--storage", url, STORAGE_ALLOWED) from None
    shown = url if parsed.password is None else parsed.render_as_string(hide_password=True)
    if parsed.get_backend_name() not in STORAGE_DIALECTS:
        raise fail("--storage", shown, f"{STORAGE_ALLOWED} (databases: {list(STORAGE_DIALECTS)})")
    if parsed.get_backend_name() == "sqlite":
        db = parsed.database
        if not db or db == ":memory:" or not Path(db).parent.is_dir():
            raise fail("--storage", shown, STORAGE_ALLOWED)
    try:
        create_engine(parsed).dispose()  # imports the driver; connects only on first use
    except (ImportError, NoSuchModuleError) as err:
        raise fail("--storage", shown, f"{STORAGE_ALLOWED} (missing driver: {err})") from None


def shown_storage(url: str | None) -> str:
    """``study.json``'s ``storage``: ``study.db``, or the URL as a record names it.

    The password is hidden, an SQLite file's path made portable
    (:func:`~agents.experiments.portable.portable_path`).
    """
    from sqlalchemy.engine import make_url

    from agents.experiments.portable import portable_path

    if url is None:
        return "study.db"
    parsed = make_url(url)
    if parsed.get_backend_name() == "sqlite" and parsed.database:
        return f"sqlite:///{portable_path(parsed.database)}"
    return parsed.render_as_string(hide_password=True)
