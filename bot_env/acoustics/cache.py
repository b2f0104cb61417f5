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
  process, once older than :data:`STALE_TEMP_SECONDS`.
* **An entry under the wrong key** (a file copied by hand): its stored metadata is compared
  with the request on load; a mismatch is a :class:`MismatchedCacheWarning` and a recompute.

The location is ``$BOT_ENV_CACHE_DIR/tl`` (default ``~/.cache/bot_env/tl``).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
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
#: cache folders already swept for stale temporaries in this process
_swept: set[Path] = set()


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
        """Remove the temporaries (``.<key8>-*.tmp``) older than :data:`STALE_TEMP_SECONDS`."""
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
            with contextlib.suppress(OSError):  # gone already, or not ours to remove
                if tmp.stat().st_mtime < cutoff:
                    tmp.unlink()

    def load(self, key: str, request: Mapping[str, Any] | None = None) -> TLField | None:
        """The cached field, or None if absent, unreadable or not the requested one.

        Parameters
        ----------
        key : str
            The entry.
        request : mapping, optional
            What the field must be (the parts its key hashes: ``frequency``, ``source_depth``,
            ``grid``, ``settings``, ``ocean``, ``pyram``, ``algorithm``); compared with what
            the field stores. An unreadable or mismatched entry warns and is removed.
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
        wrong = _mismatches(fld, request) if request else []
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

    def store(self, key: str, field: TLField) -> Path:
        """Write ``field`` atomically; returns its path (raises OSError if it cannot)."""
        path = self.path_for(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{key[:8]}-", suffix=".tmp")
        os.close(fd)
        try:
            field.save(tmp)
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
                self.store(key, field)
            except OSError as err:
                warnings.warn(
                    f"TL cache: could not write {self.path_for(key)} ({err}); the field is "
                    f"kept in memory only (set ${CACHE_ENV_VAR} to a writable folder)",
                    CacheWriteWarning,
                    stacklevel=3,
                )
        return field
