"""A disk cache of transmission-loss fields.

Each entry is keyed by a SHA-256 hash of everything that determines the field: the ocean's
physics, the frequency, the source depth, the output grid, the solver settings, the PyRAM
version and this package's post-processing version. Writes are atomic (a temporary file in the
same folder, then ``os.replace``), so two processes computing the same field at once both leave
a complete file; a truncated or corrupted entry is detected by its checksum, reported with a
warning and recomputed.

The location is ``$BOT_ENV_CACHE_DIR/tl`` (default ``~/.cache/bot_env/tl``).
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

from bot_env.acoustics.field import TLField
from bot_env.paths import cache_dir


class CorruptCacheWarning(RuntimeWarning):
    """A cache entry could not be read and is being recomputed."""


def field_key(parts: dict[str, Any]) -> str:
    """Hex SHA-256 of a canonical JSON encoding of ``parts`` (sorted keys, no spaces)."""
    text = json.dumps(parts, sort_keys=True, separators=(",", ":"), default=float)
    return hashlib.sha256(text.encode()).hexdigest()


class FieldCache:
    """Fields on disk under ``root``, one ``.npz`` file per key.

    Parameters
    ----------
    root : path, optional
        Folder of the cache; ``cache_dir() / "tl"`` by default.
    """

    def __init__(self, root: str | Path | None = None) -> None:
        self.root = Path(root) if root is not None else cache_dir() / "tl"
        self.hits = 0
        self.misses = 0

    def path_for(self, key: str) -> Path:
        """File that holds (or will hold) the entry ``key``."""
        return self.root / key[:2] / f"{key}.npz"

    def load(self, key: str) -> TLField | None:
        """The cached field, or None if absent or unreadable (then warns and removes it)."""
        path = self.path_for(key)
        if not path.exists():
            return None
        try:
            return TLField.load(path)
        except ValueError as err:
            warnings.warn(f"TL cache: {err}; recomputing", CorruptCacheWarning, stacklevel=3)
            try:
                path.unlink()
            except OSError:
                pass
            return None

    def store(self, key: str, field: TLField) -> Path:
        """Write ``field`` atomically; returns its path."""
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

    def get_or_compute(self, key: str, compute: Callable[[], TLField]) -> TLField:
        """Return the cached field for ``key``, computing and storing it on a miss."""
        field = self.load(key)
        if field is not None:
            self.hits += 1
            return field
        self.misses += 1
        field = compute()
        self.store(key, field)
        return field
