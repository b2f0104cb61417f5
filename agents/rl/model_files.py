"""A manifest's model files: their SHA-256 hashes, checked before anything is unpickled.

A ``models/manifest.json`` record holds the SHA-256 of its model file (``model_sha256``) and,
when the model has VecNormalize statistics, of those (``vecnormalize_sha256``).
:func:`check_model_files` compares the files about to be loaded with them, reading the bytes
only (both files are pickles: loading a changed one could run any code), and refuses a
mismatch with one line; a model that no manifest lists is not checked (its own run record, if
any, holds no hashes), and a manifest record without hashes (a folder written before they
were recorded) loads with an :class:`UnhashedModelWarning`. docs/rl.md, "Loading a model".

:func:`set_tensorboard_log` rewrites the TensorBoard folder an SB3 zip names in its ``data``
member (the training machine's) and nothing else.
"""

from __future__ import annotations

import copy
import hashlib
import json
import os
import tempfile
import warnings
import zipfile
from pathlib import Path
from typing import Any

from agents.rl.run_records import MODEL_HASH, STATS_HASH, manifest_record
from bot_env.validation import ConfigError

#: bytes read at a time when hashing a file
CHUNK = 1 << 20


class UnhashedModelWarning(UserWarning):
    """A model whose manifest record holds no SHA-256: its file is loaded unchecked."""


def sha256_file(path: str | Path) -> str:
    """The SHA-256 of a file's bytes (hex), read in chunks of :data:`CHUNK` bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(CHUNK):
            digest.update(chunk)
    return digest.hexdigest()


def file_hashes(model: Path, stats: Path | None) -> dict[str, str]:
    """The hash fields of a manifest record: of the model file and of its statistics, if any."""
    out = {MODEL_HASH: sha256_file(model)}
    if stats is not None:
        out[STATS_HASH] = sha256_file(stats)
    return out


def _check_one(path: Path, expected: str, key: str, manifest: Path) -> None:
    """``path`` must hash to ``expected`` (its record's ``key`` in ``manifest``)."""
    got = sha256_file(path)
    if got != expected:
        raise ConfigError(
            f"model: {path} does not match its record in {manifest}: {key} is {expected}, the "
            f"file's SHA-256 is {got}; allowed: the file the manifest was written for (restore "
            "it, e.g. `git checkout -- models/`, or train it again with "
            "scripts/train_baselines.py, which records the new hash); a changed file is not "
            "loaded, its pickles could run any code"
        )


def check_model_files(model_path: str | Path, stats_path: Path | None) -> None:
    """Refuse a model (and the statistics to load with it) its manifest record does not hash.

    Only the files' bytes are read. Nothing is checked for a model that no
    ``manifest.json`` lists (:func:`~agents.rl.run_records.manifest_record`); a record
    without ``model_sha256`` gives an :class:`UnhashedModelWarning`.

    Parameters
    ----------
    model_path : str or Path
        The model file about to be loaded.
    stats_path : Path or None
        The VecNormalize statistics about to be loaded with it; None: none are.

    Raises
    ------
    ConfigError
        One line naming the file, the record's field, the expected and the actual hash; also
        for statistics a hashed record holds no ``vecnormalize_sha256`` for.
    """
    found = manifest_record(model_path)
    if found is None:
        return
    manifest, rec = found
    path = Path(model_path)
    if MODEL_HASH not in rec:
        warnings.warn(
            f"model: {path} has no {MODEL_HASH} in its record in {manifest}: its files are "
            "loaded unchecked (scripts/portable_models.py records the hashes)",
            UnhashedModelWarning,
            stacklevel=3,
        )
        return
    _check_one(path, rec[MODEL_HASH], MODEL_HASH, manifest)
    if stats_path is None:
        return
    if STATS_HASH not in rec:
        raise ConfigError(
            f"model: {stats_path} is not in the record of {path} in {manifest} (it has no "
            f"{STATS_HASH}: the run was recorded without statistics); allowed: no statistics "
            "beside the model, or --no-normalize on `bot eval` (agent option 'normalize': "
            "false)"
        )
    _check_one(Path(stats_path), rec[STATS_HASH], STATS_HASH, manifest)


def _members(path: Path) -> tuple[list[tuple[zipfile.ZipInfo, bytes]], bytes]:
    """Every member of a zip (its entry and bytes, in order) and the zip's comment."""
    with zipfile.ZipFile(path) as zf:
        return [(info, zf.read(info)) for info in zf.infolist()], zf.comment


def tensorboard_log(path: str | Path) -> Any:
    """The ``tensorboard_log`` an SB3 zip's ``data`` member names (JSON, nothing unpickled)."""
    with zipfile.ZipFile(path) as zf:
        return json.loads(zf.read("data")).get("tensorboard_log")


def set_tensorboard_log(path: str | Path, value: str | None) -> Any:
    """Make an SB3 zip's ``data`` member name ``value`` as its ``tensorboard_log``; the old one.

    Only that JSON value changes: the ``data`` member's other bytes, every other member and
    the members' order and entries are kept (the file is replaced atomically). SB3 overrides
    the value on ``load(..., tensorboard_log=...)`` and logs nowhere else with it.

    Raises
    ------
    ConfigError
        If ``data`` does not name ``tensorboard_log`` exactly once.
    """
    path = Path(path)
    members, comment = _members(path)
    names = [info.filename for info, _ in members]
    if names.count("data") != 1:
        raise ConfigError(f"model: {path} has {names.count('data')} data members, not 1")
    at = names.index("data")
    text = members[at][1].decode("utf-8")
    old_data = json.loads(text)
    old = old_data.get("tensorboard_log")
    if old == value:
        return old
    needle = f'"tensorboard_log": {json.dumps(old)}'
    if text.count(needle) != 1:
        raise ConfigError(
            f"model: {path} names tensorboard_log {text.count(needle)} times in its data "
            "member; allowed: an SB3 zip, which names it once"
        )
    new_text = text.replace(needle, f'"tensorboard_log": {json.dumps(value)}')
    if json.loads(new_text) != {**old_data, "tensorboard_log": value}:  # never: only a value
        raise ConfigError(f"model: {path}: rewriting its tensorboard_log changed other keys")
    members[at] = (members[at][0], new_text.encode("utf-8"))
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        with zipfile.ZipFile(tmp, "w") as zf:
            for info, data in members:
                zf.writestr(copy.copy(info), data)
            zf.comment = comment
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return old
