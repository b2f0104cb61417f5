"""A disk cache of transmission-loss fields.

Each entry is keyed by a SHA-256 hash of everything that determines the field (the ocean's
physics, frequency, source depth, grid, solver settings, PyRAM and post-processing versions).
Writes are atomic (a temporary file in the same folder, then ``os.replace``); a truncated or
corrupted entry is detected by its checksum, reported with a warning and recomputed.

The edges, each handled rather than fatal or silent:

* **One computation per key across processes**: a miss takes a lock file beside the entry
  (``<key>.lock``, :mod:`filelock`); a process that waited for it loads the written entry.
* **An unwritable cache** (read-only folder, full disk): the field is kept in memory by its
  user, with a :class:`CacheWriteWarning`.
* **Orphan temporaries** of a killed writer: removed when a cache folder is first opened in a
  process. A temporary is named after its writer (``.<key8>-<pid>@<host>~<random>.tmp``, the
  host including the PID namespace on Linux): one of this host whose process is gone is
  removed at once, one of a live process never; others' (another host, an older name) once
  older than :data:`STALE_TEMP_SECONDS`.
* **An entry under the wrong key** (a file copied or renamed, a hash collision): every entry
  records the key and, when known, the request it was computed for, and every load checks
  them (and the request, if given, against the field's own metadata); a mismatch is a
  :class:`MismatchedCacheWarning` naming the file, and a recompute. An entry written before
  that record (issue 24) is checked by the key its metadata rebuild (a PyRAM field stores
  every part of it) or by the request; one that offers neither is a miss.

The location is ``$BOT_ENV_CACHE_DIR/tl`` (default ``~/.cache/bot_env/tl``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
import os
import re
import socket
import tempfile
import time
import warnings
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

from filelock import FileLock, Timeout

from bot_env.acoustics.field import TLField
from bot_env.paths import CACHE_ENV_VAR, cache_dir

#: a temporary file older than this (s) belongs to a writer that died: removed on open
STALE_TEMP_SECONDS = 3600.0
#: how long (s) a process waits for another one computing the same field before computing it
#: itself (a PyRAM field takes seconds to minutes)
LOCK_TIMEOUT_SECONDS = 3600.0
#: the part of a request each stored metadata entry answers (``TLField.metadata`` keys)
_STORED_PARTS = {
    "ocean": "ocean_key",
    "grid": "grid",
    "settings": "settings_requested",
    "pyram": "pyram_version",
    "algorithm": "algorithm_version",
}
#: the record of what an entry was computed for, in its ``TLField.metadata`` on disk only
RECORD = "cache_entry"
#: cache folders already swept for stale temporaries in this process
_swept: set[Path] = set()
#: a temporary's name: ``.<key8>-<pid>@<host>~<random>.tmp`` (:func:`_writer_tag`)
_TEMP_NAME = re.compile(r"\..{0,8}-(?P<pid>[0-9]+)@(?P<host>[^~]+)~[^~]*\.tmp")


class CorruptCacheWarning(RuntimeWarning):
    """A cache entry could not be read and is being recomputed."""


class MismatchedCacheWarning(CorruptCacheWarning):
    """A cache entry holds another field than its key's (its metadata differ from the request)."""


class CacheWriteWarning(RuntimeWarning):
    """A computed field could not be written to the cache: it is kept in memory only."""


def field_key(parts: dict[str, Any]) -> str:
    """Hex SHA-256 of a canonical JSON encoding of ``parts`` (sorted keys, no spaces)."""
    return hashlib.sha256(_canonical(parts).encode()).hexdigest()


def _canonical(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), default=float)


def _this_host() -> str:
    """The name of this host in temporaries: its host name and, on Linux, its PID namespace.

    Two containers may share a host name and a cache folder but not their PIDs; the namespace
    tells them apart. Characters other than letters, digits, ``.``, ``_`` and ``-`` become
    ``_``; a long name is shortened with a hash of it.
    """
    name = re.sub(r"[^A-Za-z0-9._-]", "_", socket.gethostname()) or "unknown"
    if len(name) > 40:
        name = f"{name[:31]}_{hashlib.sha256(name.encode()).hexdigest()[:8]}"
    with contextlib.suppress(OSError):
        namespace = os.readlink("/proc/self/ns/pid")  # "pid:[4026531836]"
        name += "+" + re.sub(r"[^0-9]", "", namespace)
    return name


def _writer_tag() -> str:
    """``<pid>@<host>``: who writes a temporary (see :func:`_writer_is_dead`)."""
    return f"{os.getpid()}@{_this_host()}"


def _writer_is_dead(name: str) -> bool | None:
    """Whether the writer named in temporary ``name`` is gone; None if that cannot be told.

    Told only for a writer of this host (and PID namespace) on POSIX, by ``os.kill(pid, 0)``:
    no such process is dead; a process of another user is alive.
    """
    match = _TEMP_NAME.fullmatch(name)
    if match is None or os.name != "posix" or match["host"] != _this_host():
        return None
    pid = int(match["pid"])
    if pid <= 0:  # 0 and below name process groups, not a writer
        return None
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:  # alive, another user's
        return False
    except OSError:
        return None
    return False


def _record_mismatches(fld: TLField, key: str, request: Mapping[str, Any] | None) -> list[str]:
    """How the entry's record of what it was computed for differs from ``key`` and ``request``.

    An entry without a record (written before issue 24) is checked by the key rebuilt from its
    metadata, if they hold every part; without those either, unverifiable unless a request
    is given (then checked by :func:`_mismatches` only).
    """
    record = fld.metadata.pop(RECORD, None)
    if not isinstance(record, dict):
        parts = _rebuilt_parts(fld)
        if parts is None:
            return [] if request else ["no record of its key, nothing to rebuild it from"]
        rebuilt = field_key(parts)
        return [] if rebuilt == key else [f"computed for key {rebuilt[:12]}… by its metadata"]
    if record.get("key") != key:
        return [f"recorded for key {str(record.get('key'))[:12]}…"]
    stored = record.get("request")
    if stored is None:
        return []
    if not isinstance(stored, dict) or field_key(stored) != key:
        return ["its recorded request does not hash to its key"]
    if request is None:
        return []
    return [f"another {part}" for part in _differing_parts(stored, request)]


def _differing_parts(stored: Mapping[str, Any], request: Mapping[str, Any]) -> list[str]:
    """The names of the parts in which two requests differ (canonical JSON), sorted."""
    names = sorted(set(stored) | set(request))
    return [n for n in names if _canonical(stored.get(n)) != _canonical(request.get(n))]


def _rebuilt_parts(fld: TLField) -> dict[str, Any] | None:
    """The key parts of a field computed by PyRAM, from what it stores; None if incomplete."""
    if not all(stored in fld.metadata for stored in _STORED_PARTS.values()):
        return None
    parts = {part: fld.metadata[stored] for part, stored in _STORED_PARTS.items()}
    return {**parts, "frequency": float(fld.frequency), "source_depth": float(fld.source_depth)}


def _mismatches(fld: TLField, request: Mapping[str, Any]) -> list[str]:
    """How a loaded field differs from the request (empty: it matches), on what it stores."""
    out = []
    for name in ("frequency", "source_depth"):
        if name in request:
            got, want = float(getattr(fld, name)), float(request[name])
            if not math.isclose(got, want, rel_tol=1e-9, abs_tol=1e-6):
                out.append(f"{name} {got:g} (requested {want:g})")
    for part, stored in _STORED_PARTS.items():
        if part in request and stored in fld.metadata:
            if _canonical(fld.metadata[stored]) != _canonical(request[part]):
                out.append(f"another {part}")
    return out


class FieldCache:
    """Fields on disk under ``root``, one ``.npz`` file per key.

    Parameters
    ----------
    root : path, optional
        Folder of the cache; ``cache_dir() / "tl"`` by default.
    """

    def __init__(self, root: str | Path | None = None) -> None:
        self.root = Path(root) if root is not None else cache_dir() / "tl"
        self.misses = 0
        self._sweep_stale_temporaries()

    def path_for(self, key: str) -> Path:
        """File that holds (or will hold) the entry ``key``."""
        return self.root / key[:2] / f"{key}.npz"

    def _sweep_stale_temporaries(self) -> None:
        """Remove the temporaries (``.<key8>-*.tmp``) of dead writers.

        A writer of this host is dead when its process is gone (:func:`_writer_is_dead`);
        a temporary whose writer cannot be told (another host, an older name) is taken for
        a dead writer's once older than :data:`STALE_TEMP_SECONDS`.
        """
        try:
            root = self.root.resolve()
        except OSError:
            return
        if root in _swept:
            return
        _swept.add(root)
        cutoff = time.time() - STALE_TEMP_SECONDS
        try:
            candidates = list(root.glob("*/.*.tmp"))
        except OSError:  # not a folder, unreadable: nothing to sweep
            return
        for tmp in candidates:
            dead = _writer_is_dead(tmp.name)
            with contextlib.suppress(OSError):  # gone already, or not ours to remove
                if dead or (dead is None and tmp.stat().st_mtime < cutoff):
                    tmp.unlink()

    def load(self, key: str, request: Mapping[str, Any] | None = None) -> TLField | None:
        """The cached field, or None if absent, unreadable or not the requested one.

        Without a request, the key the entry records is still checked (see the module's
        notes for entries written before that record).

        Parameters
        ----------
        key : str
            The entry.
        request : mapping, optional
            What the field must be (the parts its key hashes: ``frequency``, ``source_depth``,
            ``grid``, ``settings``, ``ocean``, ``pyram``, ``algorithm``); compared with what
            the field stores and with the request the entry records. An unreadable or
            mismatched entry warns and is removed.
        """
        path = self.path_for(key)
        if not path.exists():
            return None
        try:
            fld = TLField.load(path)
        except ValueError as err:
            warnings.warn(f"TL cache: {err}; recomputing", CorruptCacheWarning, stacklevel=3)
            self._remove(path)
            return None
        wrong = _record_mismatches(fld, key, request)
        wrong += _mismatches(fld, request) if request else []
        if wrong:
            warnings.warn(
                f"TL cache: {path} holds another field than its key's ({', '.join(wrong)}); "
                "recomputing",
                MismatchedCacheWarning,
                stacklevel=3,
            )
            self._remove(path)
            return None
        return fld

    @staticmethod
    def _remove(path: Path) -> None:
        with contextlib.suppress(OSError):
            path.unlink()

    def store(self, key: str, field: TLField, request: Mapping[str, Any] | None = None) -> Path:
        """Write ``field`` atomically; returns its path (raises OSError if it cannot).

        The file records ``key`` and ``request`` (what the field was computed for: see
        :meth:`load`) in its metadata; the ``field`` passed is not changed.
        """
        path = self.path_for(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        record = {
            "key": key,
            "request": None if request is None else json.loads(_canonical(request)),
        }
        entry = dataclasses.replace(field, metadata={**field.metadata, RECORD: record})
        prefix = f".{key[:8]}-{_writer_tag()}~"
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=prefix, suffix=".tmp")
        os.close(fd)
        try:
            entry.save(tmp)
            with open(tmp, "rb") as fh:
                os.fsync(fh.fileno())
            os.replace(tmp, path)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
        return path

    @contextlib.contextmanager
    def _lock(self, key: str) -> Iterator[None]:
        """Hold the lock file of ``key`` (across processes), if it can be made.

        A holder that does not finish within :data:`LOCK_TIMEOUT_SECONDS` is not waited for.
        """
        lock_path = self.path_for(key).with_suffix(".lock")
        lock: FileLock | None = None
        try:
            lock_path.parent.mkdir(parents=True, exist_ok=True)
            writable = os.access(lock_path.parent, os.W_OK) and (
                not lock_path.exists() or os.access(lock_path, os.W_OK)
            )
            if writable:  # else a read-only folder or file system: no lock to take
                lock = FileLock(str(lock_path), timeout=LOCK_TIMEOUT_SECONDS)
                lock.acquire()
        except Timeout:  # (a TimeoutError, so an OSError: caught first)
            lock = None
            warnings.warn(
                f"TL cache: {lock_path} still held after {LOCK_TIMEOUT_SECONDS:g} s; "
                "computing the field here too",
                CacheWriteWarning,
                stacklevel=4,
            )
        except OSError:  # the folder cannot be made or written
            lock = None
        try:
            yield
        finally:
            if lock is not None:
                lock.release()

    def get_or_compute(
        self, key: str, compute: Callable[[], TLField], request: Mapping[str, Any] | None = None
    ) -> TLField:
        """The cached field for ``key``, computed (under the key's lock) and stored on a miss.

        ``request``: see :meth:`load`.
        """
        field = self.load(key, request)
        if field is not None:
            return field
        with self._lock(key):
            field = self.load(key, request)  # written by the process we waited for
            if field is not None:
                return field
            self.misses += 1
            field = compute()
            try:
                self.store(key, field, request)
            except OSError as err:
                warnings.warn(
                    f"TL cache: could not write {self.path_for(key)} ({err}); the field is "
                    f"kept in memory only (set ${CACHE_ENV_VAR} to a writable folder)",
                    CacheWriteWarning,
                    stacklevel=3,
                )
        return field
