"""The hyperparameters a continued model (``bot train -i``) trains with: those it was trained with.

:func:`continued_entry` finds them, in order, in

1. the ``--config`` file, when one is given (it wins, and a line says so);
2. the model's run folder: ``config.yaml`` of a ``bot train`` run (its ``bot_train`` section,
   else ``run.json``'s options, for the training vector env and the held-out evaluations), or
   ``<env>/config.yml`` of an rl-zoo3 run;
3. its record in the ``manifest.json`` of its models folder (a committed model has no run
   folder): the hyperparameter file the record names (``options.hyperparameters``), with the
   record's own ``n_envs``, ``normalize``, ``vec``, ``eval_freq``, ``eval_episodes`` and
   ``env_kwargs``;

and refuses a model with none of these (one line: pass ``--config``). Whatever the source,
the scalar hyperparameters the model file itself saved (``gamma``, ``learning_rate``,
``batch_size``, ``n_envs``, ...: :data:`SAVED_KEYS`, read from the zip's JSON ``data``, never
unpickled) must equal the entry's, so that a hyperparameter file edited since the model was
trained is refused instead of silently mixed in.
"""

from __future__ import annotations

import json
import math
import zipfile
from pathlib import Path
from typing import Any

from agents.rl.hyperparameters import BOT_TRAIN_KEYS, BOT_TRAIN_SECTION, load_hyperparameters
from agents.rl.run_records import manifest_record, record_n_envs
from bot_env.paths import config_dir
from bot_env.validation import ConfigError, fail

__all__ = ["SAVED_KEYS", "continued_entry", "saved_model_data", "saved_value"]

#: the entry keys a saved SB3 model stores as it was given (SB3 changes DQN's
#: ``target_update_interval`` and a continuation ``learning_starts``: not compared)
SAVED_KEYS = (
    "n_envs",
    "learning_rate",
    "gamma",
    "gae_lambda",
    "ent_coef",
    "vf_coef",
    "max_grad_norm",
    "n_steps",
    "batch_size",
    "n_epochs",
    "buffer_size",
    "gradient_steps",
    "tau",
    "exploration_fraction",
    "exploration_initial_eps",
    "exploration_final_eps",
)


def continued_entry(
    path: Path, algo: str, env_id: str, config_path: str | Path | None
) -> tuple[dict[str, Any], str, str]:
    """The entry a continuation of the model ``path`` trains with (see the module docstring).

    Parameters
    ----------
    path : Path
        The model file to continue (checked to exist, its record's algorithm and env too).
    algo, env_id : str
        The run's algorithm (ours) and env id.
    config_path : str or Path or None
        ``--config``: it wins over the model's record.

    Returns
    -------
    entry : dict
        The hyperparameter entry, as a file holds it.
    source : str
        Where it comes from, for messages and ``run.json``.
    line : str
        The one line that says which source was used (``bot train`` prints it).

    Raises
    ------
    ConfigError
        For a model with no record of its hyperparameters and no ``--config``, a record that
        names a hyperparameter file that is not here, or an entry whose values differ from
        those the model file saved.
    """
    if config_path is not None:
        entry = load_hyperparameters(algo, env_id, config_path)
        try:
            found = _recorded_entry(path, algo, env_id)
        except ConfigError:  # a record it cannot use: --config is what it trains with anyway
            found = None
        record = f"not those of its run record {found[1]}" if found else "it has no run record"
        line = f"continuing {path} with the hyperparameters of {config_path} (--config; {record})"
        return entry, str(config_path), line
    found = _recorded_entry(path, algo, env_id)
    if found is None:
        raise ConfigError(
            f"trained-agent: {path} has no record of the hyperparameters it was trained with "
            "(no config.yaml beside it as `bot train` writes, no rl-zoo3 <env>/config.yml, no "
            "record in the manifest.json of its models folder); allowed: such a model, or "
            "--config FILE to continue it with that file's hyperparameters"
        )
    entry, source, line = found
    check_saved_hyperparameters(path, entry, source)
    return entry, source, line


def _recorded_entry(path: Path, algo: str, env_id: str) -> tuple[dict, str, str] | None:
    """The entry of the model's run folder, else of its manifest record (None: neither)."""
    found = _run_folder_entry(path, algo, env_id)
    return found if found is not None else _manifest_entry(path, algo, env_id)


def _run_folder_entry(path: Path, algo: str, env_id: str) -> tuple[dict, str, str] | None:
    """The entry of the model's run folder: ``bot train``'s ``config.yaml``, or rl-zoo3's."""
    from agents.rl.zoo import load_zoo_yaml, zoo_run_files

    own = path.parent / "config.yaml"
    if own.is_file():
        entry = load_hyperparameters(algo, env_id, own)
        note = ""
        if not _has_section(own):  # a run made before config.yaml kept bot train's options
            options = _run_json_options(path.parent / "run.json")
            for key in BOT_TRAIN_KEYS:
                if key in options and key not in entry:
                    entry[key] = options[key]
            note = " and the options of its run.json"
        line = f"continuing {path} with the hyperparameters of its run record {own}{note}"
        return entry, str(own), line
    files = zoo_run_files(path)
    if files is not None and files[1].is_file():
        zoo = load_zoo_yaml(files[1])
        if not isinstance(zoo, dict):
            raise fail(f"trained-agent: {files[1]}", zoo, "rl-zoo3's saved hyperparameters")
        zoo.setdefault("n_envs", 1)  # rl-zoo3's defaults
        zoo.setdefault("normalize", False)
        line = f"continuing {path} with the hyperparameters of its rl-zoo3 run record {files[1]}"
        return zoo, str(files[1]), line
    return None


def _has_section(config: Path) -> bool:
    """Whether a run's ``config.yaml`` has the ``bot_train`` section (it was read already)."""
    import yaml

    spec = yaml.safe_load(config.read_text())
    return isinstance(spec, dict) and BOT_TRAIN_SECTION in spec


def _run_json_options(run_json: Path) -> dict[str, Any]:
    """``options`` of a ``bot train`` run's ``run.json`` (``{}`` if it has none)."""
    try:
        info = json.loads(run_json.read_text())
    except (OSError, json.JSONDecodeError):
        return {}
    options = info.get("options") if isinstance(info, dict) else None
    return options if isinstance(options, dict) else {}


def _manifest_entry(path: Path, algo: str, env_id: str) -> tuple[dict, str, str] | None:
    """The entry a manifest record gives: its hyperparameter file's, with its run settings."""
    found = manifest_record(path)
    if found is None:
        return None
    manifest, rec = found
    recorded = rec.get("options")
    options: dict[str, Any] = recorded if isinstance(recorded, dict) else {}
    named = options.get("hyperparameters")
    field = f"trained-agent: {path}: its record in {manifest}: options.hyperparameters"
    allowed = "the hyperparameter file it was trained with, or --config FILE with its values"
    if not isinstance(named, str) or not named:
        raise fail(field, named, allowed)
    candidates = _candidates(Path(named), manifest)
    file = next((c for c in candidates if c.is_file()), None)
    if file is None:
        looked = ", ".join(str(c) for c in candidates)
        raise fail(field, named, f"{allowed} (not found; looked for {looked})")
    entry = load_hyperparameters(algo, env_id, file)
    entry["n_envs"] = record_n_envs(rec)
    if isinstance(rec.get("normalize"), bool):
        entry["normalize"] = rec["normalize"]
    for key in BOT_TRAIN_KEYS:
        if key in options:
            entry[key] = options[key]
    if isinstance(rec.get("env_kwargs"), dict):
        entry["env_kwargs"] = dict(rec["env_kwargs"])
    settings = ", ".join(
        f"{k} {entry[k]}" for k in ("n_envs", "vec", "normalize") if entry.get(k) is not None
    )
    line = (
        f"continuing {path} with the hyperparameters of {file} (entry {env_id}), named by its "
        f"record in {manifest}, and the record's {settings}"
    )
    return entry, str(file), line  # a path: run.json's options.hyperparameters


def _candidates(named: Path, manifest: Path) -> list[Path]:
    """Where a recorded hyperparameter file may be: as recorded, else in the checkout."""
    if named.is_absolute():
        return [named]
    out = [manifest.parent.parent / named, config_dir().parent / named]
    return list(dict.fromkeys(p.resolve() for p in out))


def saved_model_data(path: Path) -> dict[str, Any]:
    """The JSON ``data`` of an SB3 model zip (its plain attributes; nothing is unpickled).

    ``{}`` for a file without one (the loading reports a bad file later, naming it).
    """
    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(archive.read("data"))
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return {}
    return data if isinstance(data, dict) else {}


def saved_value(value: Any) -> Any:
    """A value of a model's ``data`` as it was given (a constant schedule: its ``val``).

    rl-zoo3 passes ``learning_rate`` as SB3's ``ConstantSchedule``, saved with its ``val`` in
    the JSON.
    """
    if isinstance(value, dict) and "ConstantSchedule" in str(value.get(":type:", "")):
        return value.get("val")
    return value


def _plain_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def check_saved_hyperparameters(path: Path, entry: dict[str, Any], source: str) -> None:
    """The entry's :data:`SAVED_KEYS` must be the values the model file saved.

    Raises
    ------
    ConfigError
        Naming the key, both values and the entry's source, for the first that differs.
    """
    data = saved_model_data(path)
    for key in SAVED_KEYS:
        ours, saved = entry.get(key), saved_value(data.get(key))
        if not (_plain_number(ours) and _plain_number(saved)):
            continue  # a schedule, a default, or not saved as a number
        assert ours is not None and saved is not None
        if not math.isclose(float(ours), float(saved), rel_tol=1e-9, abs_tol=0.0):
            raise ConfigError(
                f"trained-agent: {path} was trained with {key} {saved!r} (saved in the model "
                f"file) but {source} gives {ours!r}; allowed: the hyperparameters it was "
                "trained with (the file changed since?), or --config FILE to continue it with "
                "other values on purpose"
            )
