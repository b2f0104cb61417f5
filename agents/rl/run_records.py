"""What a model's run record says about its training: algorithm, env, seed, envs, features.

``run.json`` beside a ``bot train`` model, rl-zoo3's ``<env>/args.yml`` and ``config.yml``, or
its record in the ``manifest.json`` of its models folder (:func:`model_run_record`); a
malformed record is a ConfigError naming the file.
"""

from __future__ import annotations

import copy
import functools
import json
from dataclasses import dataclass, field
from pathlib import Path, PurePath
from typing import Any

import yaml

from agents.rl.algorithms import RL_VARIANTS
from agents.rl.hyperparameters import run_settings
from bot_env.sim.features import OBSERVATION_FEATURES
from bot_env.validation import ConfigError, as_float, as_int, fail

#: the keys every ``models/manifest.json`` record has (``scripts/train_baselines.py``)
MANIFEST_KEYS = ("algo", "env", "seed", "model", "timesteps", "wall_time_s")
#: a record's SHA-256 of its model file and of its VecNormalize statistics (hex; optional keys,
#: checked before loading: :mod:`agents.rl.model_files`)
MODEL_HASH, STATS_HASH = "model_sha256", "vecnormalize_sha256"
_HEX = frozenset("0123456789abcdef")


@dataclass(frozen=True)
class RunRecord:
    """What a model's run record says about its training.

    Attributes
    ----------
    algo : str
        The algorithm it was trained with.
    env : str
        The env id it was trained on.
    seed : int
        Its training seed: its training envs reset with ``seed .. seed + n_envs - 1`` and its
        evaluation env with ``EVAL_SEED_OFFSET + seed``.
    n_envs : int
        Its number of training envs.
    normalize : bool or None
        Whether it was trained on VecNormalize-d observations (None: not recorded).
    source : Path
        The file the record comes from (``run.json`` or ``manifest.json``).
    observation_features : str or None
        The observation it was trained on (:func:`record_features`); None: the default.
    env_kwargs : dict
        The env kwargs it was trained with, as recorded (a variant's included; ``{}``: none):
        :mod:`agents.rl.trained_env` compares their scenario with an env's.
    """

    algo: str
    env: str
    seed: int
    n_envs: int
    normalize: bool | None
    source: Path
    observation_features: str | None = None
    env_kwargs: dict[str, Any] = field(default_factory=dict, hash=False, compare=False)


def record_features(env_kwargs: Any, name: Any, field: str) -> str | None:
    """The observation features a run record names, checked (None: the default observation).

    ``env_kwargs["observation_features"]`` when the record has it, else that of the variant
    ``name`` (:data:`~agents.rl.algorithms.RL_VARIANTS`). Raises ConfigError naming ``field``.
    """
    if env_kwargs is None:
        env_kwargs = {}
    if not isinstance(env_kwargs, dict):
        raise fail(f"{field}.env_kwargs", env_kwargs, "a mapping of env overrides")
    if "observation_features" in env_kwargs:
        value = env_kwargs["observation_features"]
    elif isinstance(name, str) and name in RL_VARIANTS:
        value = RL_VARIANTS[name]["env_kwargs"].get("observation_features")
    else:
        value = None
    if value is not None and value not in OBSERVATION_FEATURES:
        allowed = "None or " + " or ".join(repr(v) for v in OBSERVATION_FEATURES)
        raise fail(f"{field}.env_kwargs.observation_features", value, allowed)
    return None if value is None else str(value)


def model_inside(models: Path, model: str, field: str) -> Path:
    """The file a manifest record's ``model`` names, which must lie inside ``models``.

    Raises
    ------
    ConfigError
        For an absolute path, a ``..`` part, or a path that resolves (through links) outside.
    """
    allowed = (
        f"a path inside {models} (relative, without '..'): loading a model runs the pickles "
        "in its files, so a manifest may only name files of its own folder"
    )
    pure = PurePath(model)
    if pure.is_absolute() or ".." in pure.parts or not pure.parts:
        raise fail(field, model, allowed)
    root = Path(models).resolve()
    path = (root / pure).resolve()
    if not path.is_relative_to(root):
        raise fail(field, model, f"{allowed} (it resolves to {path})")
    return path


def _strict_int(value: Any, field: str, ge: int) -> int:
    """An int as JSON stores it (not ``"0"``, ``0.0`` or ``true``), ``>= ge``."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise fail(field, value, f"an integer >= {ge}")
    return as_int(value, field, ge=ge)


def _check_record(rec: Any, i: int, path: Path) -> dict[str, Any]:
    """A manifest record with its required keys, of the right types, its model inside."""
    field = f"rl.models: {path}, record {i}"
    if not isinstance(rec, dict):
        raise fail(field, rec, f"a mapping with keys {list(MANIFEST_KEYS)}")
    missing = [k for k in MANIFEST_KEYS if k not in rec]
    if missing:
        raise ConfigError(
            f"{field} has no {', '.join(map(repr, missing))}; required keys: "
            f"{list(MANIFEST_KEYS)} (scripts/train_baselines.py writes them)"
        )
    for key in ("algo", "env", "model"):
        if not isinstance(rec[key], str) or not rec[key]:
            raise fail(f"{field}.{key}", rec[key], "a non-empty string")
    _strict_int(rec["seed"], f"{field}.seed", 0)
    _strict_int(rec["timesteps"], f"{field}.timesteps", 1)
    as_float(rec["wall_time_s"], f"{field}.wall_time_s", ge=0)
    if "n_envs" in rec:
        _strict_int(rec["n_envs"], f"{field}.n_envs", 1)
    if "name" in rec and (not isinstance(rec["name"], str) or not rec["name"]):
        raise fail(f"{field}.name", rec["name"], "a non-empty string (an algorithm variant)")
    for key in (MODEL_HASH, STATS_HASH):
        value = rec.get(key)
        if key in rec and not (isinstance(value, str) and len(value) == 64 and _HEX >= set(value)):
            raise fail(f"{field}.{key}", value, "a SHA-256 as 64 lower-case hex digits")
    record_features(rec.get("env_kwargs"), rec.get("name"), field)
    model_inside(path.parent, rec["model"], f"{field}.model")
    return rec


def read_manifest_records(path: Path) -> list[dict]:
    """The records of the manifest file ``path``, each checked (keys, types, model inside).

    Raises ConfigError naming the file and the record.
    """
    try:
        records = json.loads(Path(path).read_text())
    except json.JSONDecodeError as err:
        raise ConfigError(f"rl.models: {path} is not valid JSON ({err})") from None
    except OSError as err:
        raise ConfigError(f"rl.models: {path} could not be read ({err})") from None
    if not isinstance(records, list):
        raise fail("rl.models manifest", type(records).__name__, "a JSON list of records")
    return [_check_record(rec, i, Path(path)) for i, rec in enumerate(records)]


def record_n_envs(rec: dict[str, Any]) -> int:
    """A manifest record's number of training envs: its own, else its hyperparameter file's."""
    if "n_envs" in rec:
        return int(rec["n_envs"])
    return run_settings(rec["algo"], rec["env"]).n_envs


def _read_run_files(run_json: Path) -> tuple[Any, Any]:
    """``run.json`` and the ``config.yaml`` beside it (``{}`` if absent), parsed."""
    try:
        info = json.loads(run_json.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise ConfigError(
            f"model: its run record {run_json} could not be read ({err}); allowed: the "
            "run.json `bot train` wrote"
        ) from None
    config_path = run_json.with_name("config.yaml")
    config: Any = {}
    if config_path.exists():
        try:
            config = yaml.safe_load(config_path.read_text()) or {}
        except (OSError, yaml.YAMLError) as err:
            msg = " ".join(str(err).split())
            raise ConfigError(f"model: {config_path} could not be read ({msg})") from None
    return info, config


def _mapping_or_none(value: Any) -> dict[str, Any] | None:
    """``value`` if it is a mapping (the ``env_kwargs`` of a hyperparameter entry), else None."""
    return value if isinstance(value, dict) else None


def _bot_train_record(run_json: Path) -> RunRecord:
    """A ``bot train`` run's record: ``run.json``, else ``config.yaml``, else the entry's file."""
    info, config = _read_run_files(run_json)
    if not isinstance(info, dict) or not all(k in info for k in ("algo", "env", "seed")):
        raise fail(f"model: run record {run_json}", info, "a mapping with algo, env and seed")
    if not isinstance(config, dict):
        raise fail(f"model: {run_json.with_name('config.yaml')}", config, "a mapping")
    nested = config.get(info["env"])
    entry: dict[str, Any] = nested if isinstance(nested, dict) else config
    seed = _strict_int(info["seed"], f"model: {run_json}: seed", 0)
    if "n_envs" in info:
        n_envs = _strict_int(info["n_envs"], f"model: {run_json}: n_envs", 1)
    elif "n_envs" in entry:
        n_envs = _strict_int(entry["n_envs"], f"model: {run_json.parent}/config.yaml: n_envs", 1)
    else:
        n_envs = run_settings(str(info["algo"]), str(info["env"])).n_envs
    normalize = info.get("normalize", entry.get("normalize"))
    if isinstance(normalize, (str, dict)):  # VecNormalize options (rl-zoo3's form)
        normalize = True
    env_kwargs = info.get("env_kwargs", _mapping_or_none(entry.get("env_kwargs")))
    return RunRecord(
        algo=str(info["algo"]),
        env=str(info["env"]),
        seed=seed,
        n_envs=n_envs,
        normalize=normalize if isinstance(normalize, bool) else None,
        source=run_json,
        observation_features=record_features(env_kwargs, None, f"model: {run_json}"),
        env_kwargs=dict(env_kwargs or {}),
    )


def _zoo_record(args_yml: Path, config_yml: Path) -> RunRecord:
    """The record of an rl-zoo3 run: ``<env>/args.yml`` (algo, env, seed) and ``config.yml``."""
    from agents.rl.zoo import ZOO_ALGOS, load_zoo_yaml

    args = load_zoo_yaml(args_yml)
    if not isinstance(args, dict) or not all(k in args for k in ("algo", "env", "seed")):
        raise fail(f"model: rl-zoo3 run record {args_yml}", args, "rl-zoo3's args.yml")
    config = load_zoo_yaml(config_yml) if config_yml.is_file() else {}
    config = config if isinstance(config, dict) else {}
    ours = {zoo: algo for algo, zoo in ZOO_ALGOS.items()}
    normalize = config.get("normalize", False)
    env_kwargs = _mapping_or_none(config.get("env_kwargs", args.get("env_kwargs")))
    return RunRecord(
        algo=ours.get(str(args["algo"]), str(args["algo"])),
        env=str(args["env"]),
        seed=_strict_int(args["seed"], f"model: {args_yml}: seed", 0),
        n_envs=_strict_int(config.get("n_envs", 1), f"model: {config_yml}: n_envs", 1),
        normalize=True if isinstance(normalize, (str, dict)) else bool(normalize),
        source=args_yml,
        observation_features=record_features(env_kwargs, None, f"model: {config_yml}"),
        env_kwargs=dict(env_kwargs or {}),
    )


@functools.lru_cache(maxsize=8)
def _models_of(manifest: Path, stamp: tuple[int, int]) -> dict[Path, dict[str, Any]]:
    """The checked records of a manifest by resolved model file (each file's first), per version."""
    out: dict[Path, dict[str, Any]] = {}
    for rec in read_manifest_records(manifest):
        out.setdefault((manifest.parent / rec["model"]).resolve(), rec)
    return out


def manifest_record(model_path: str | Path) -> tuple[Path, dict[str, Any]] | None:
    """The ``manifest.json`` listing a model file and (a copy of) its record; None if none does.

    The manifest of a ``<models>/<algo>/<env>/<seed>.zip`` is ``<models>/manifest.json``
    (``scripts/train_baselines.py``'s layout); its records are checked
    (:func:`read_manifest_records`), once per version (mtime, size) of the file. Raises
    ConfigError for an unreadable manifest.
    """
    path = Path(model_path).resolve()
    if len(path.parents) < 3 or not (path.parents[2] / "manifest.json").exists():
        return None
    manifest = path.parents[2] / "manifest.json"
    st = manifest.stat()
    rec = _models_of(manifest, (st.st_mtime_ns, st.st_size)).get(path)
    return None if rec is None else (manifest, copy.deepcopy(rec))


def model_run_record(model_path: str | Path) -> RunRecord | None:
    """What a model file was trained on, from its run record; None if it has none.

    ``run.json`` beside it, else rl-zoo3's ``<env>/args.yml`` and ``config.yml``, else its
    record in the ``manifest.json`` of ``<models>/<algo>/<env>/<seed>.zip``. Raises
    ConfigError for an unreadable record.
    """
    from agents.rl.zoo import zoo_run_files

    path = Path(model_path).resolve()
    run_json = path.parent / "run.json"
    if run_json.exists():
        return _bot_train_record(run_json)
    zoo = zoo_run_files(path)
    if zoo is not None:
        return _zoo_record(*zoo)
    found = manifest_record(path)
    if found is None:
        return None
    manifest, rec = found
    normalize = rec.get("normalize")
    env_kwargs = dict(rec.get("env_kwargs") or {})
    if rec.get("name") in RL_VARIANTS:  # a variant's own env kwargs, where it does not record them
        env_kwargs = {**RL_VARIANTS[rec["name"]]["env_kwargs"], **env_kwargs}
    return RunRecord(
        algo=rec["algo"],
        env=rec["env"],
        seed=int(rec["seed"]),
        n_envs=record_n_envs(rec),
        normalize=normalize if isinstance(normalize, bool) else None,
        source=manifest,
        observation_features=record_features(
            rec.get("env_kwargs"), rec.get("name"), f"model: {manifest}"
        ),
        env_kwargs=env_kwargs,
    )
