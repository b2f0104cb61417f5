"""The transmission-loss field type: a PyRAM field on a regular grid, its lookup, its file."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


class FieldLookupError(ValueError):
    """A lookup was asked at a non-finite range or depth."""


@dataclass(frozen=True, eq=False)
class TLField:
    """Transmission loss (dB) from one source depth, on a regular (depth, range) grid.

    Attributes
    ----------
    ranges : np.ndarray, shape (R,)
        Horizontal ranges (m), regular, starting at 0.
    depths : np.ndarray, shape (Z,)
        Receiver depths (m), regular, starting at 0.
    values : np.ndarray, shape (Z, R)
        Transmission loss in dB re 1 m, ``values[iz, ir]`` at ``(depths[iz], ranges[ir])``.
    source_depth : float
        Source depth (m).
    frequency : float
        Frequency (Hz).
    absorption_db_per_m : float
        Volume absorption included in ``values`` (dB/m), also used beyond ``max_range``.
    metadata : dict
        Ocean, grid, solver settings, PyRAM version, wall time.
    """

    ranges: np.ndarray
    depths: np.ndarray
    values: np.ndarray
    source_depth: float
    frequency: float
    absorption_db_per_m: float = 0.0
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        z, r, v = self.depths, self.ranges, self.values
        if v.shape != (z.size, r.size):
            raise ValueError(
                f"TLField.values: shape {v.shape} does not match (len(depths), len(ranges)) = "
                f"({z.size}, {r.size})"
            )
        if r.size < 2 or z.size < 2:
            raise ValueError("TLField: need at least 2 ranges and 2 depths")
        if not np.isfinite(v).all():  # the kernels rely on it (kernels._row_lerp)
            bad = int(np.size(v) - np.isfinite(v).sum())
            raise ValueError(
                f"TLField.values: got {bad} non-finite losses; allowed: finite dB everywhere"
            )

    @property
    def max_range(self) -> float:
        """Largest range (m) of the grid."""
        return float(self.ranges[-1])

    @property
    def max_depth(self) -> float:
        """Deepest receiver depth (m) of the grid."""
        return float(self.depths[-1])

    @property
    def range_step(self) -> float:
        """Range step (m) of the grid."""
        return float(self.ranges[1] - self.ranges[0])

    @property
    def depth_step(self) -> float:
        """Depth step (m) of the grid."""
        return float(self.depths[1] - self.depths[0])

    def tl(self, range_m: np.ndarray | float, depth_m: np.ndarray | float) -> np.ndarray:
        """Bilinear lookup of the loss (dB): :func:`bot_env.acoustics.kernels.bilinear`.

        Parameters
        ----------
        range_m : array_like
            Horizontal ranges (m); any shape broadcastable with ``depth_m``.
        depth_m : array_like
            Receiver depths (m, positive down).

        Returns
        -------
        np.ndarray
            Loss in dB, of the broadcast shape; a negative range is ``|r|`` (outside the grid:
            :func:`~bot_env.acoustics.kernels.bilinear`, ``docs/acoustics.md``).

        Raises
        ------
        FieldLookupError
            If any range or depth is NaN or infinite.
        """
        from bot_env.acoustics.kernels import tl_lookup

        r, z = np.broadcast_arrays(
            np.asarray(range_m, dtype=float), np.asarray(depth_m, dtype=float)
        )
        out, finite = tl_lookup(
            self._grid_values,
            np.ascontiguousarray(r).reshape(-1),
            np.ascontiguousarray(z).reshape(-1),
            self.range_step,
            self.depth_step,
            self.max_range,
            self.max_depth,
            float(self.absorption_db_per_m),
        )
        if not finite:
            raise FieldLookupError("TLField.tl: range_m and depth_m must be finite; got NaN or inf")
        return out.reshape(r.shape)

    @property
    def _grid_values(self) -> np.ndarray:
        """``values`` as contiguous float64 (the kernel's input), made once."""
        values = self.__dict__.get("_values_f64")
        if values is None:
            values = np.ascontiguousarray(self.values, dtype=np.float64)
            object.__setattr__(self, "_values_f64", values)
        return values

    def checksum(self) -> str:
        """SHA-256 of the grids and values (detects a corrupted cache entry)."""
        h = hashlib.sha256()
        for a in (self.ranges, self.depths, self.values):
            h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
        return h.hexdigest()

    def save(self, path: str | Path) -> None:
        """Write the field to ``path`` (``.npz``, no pickle). Not atomic: see ``FieldCache``."""
        meta = {
            "source_depth": self.source_depth,
            "frequency": self.frequency,
            "absorption_db_per_m": self.absorption_db_per_m,
            "metadata": self.metadata,
            "checksum": self.checksum(),
        }
        with open(path, "wb") as fh:
            np.savez(
                fh,
                ranges=self.ranges,
                depths=self.depths,
                values=self.values,
                meta=np.array(json.dumps(meta)),
            )

    @classmethod
    def load(cls, path: str | Path) -> TLField:
        """Read a field written by :meth:`save` and verify its checksum.

        Raises
        ------
        ValueError
            If the file is truncated, not a field, or its checksum does not match.
        """
        try:
            with np.load(path, allow_pickle=False) as data:
                meta = json.loads(str(data["meta"]))
                fld = cls(
                    ranges=data["ranges"],
                    depths=data["depths"],
                    values=data["values"],
                    source_depth=float(meta["source_depth"]),
                    frequency=float(meta["frequency"]),
                    absorption_db_per_m=float(meta["absorption_db_per_m"]),
                    metadata=meta["metadata"],
                )
        except Exception as err:  # zipfile, OSError, KeyError, JSON... all mean "unreadable"
            raise ValueError(
                f"{path}: not a readable TL field ({type(err).__name__}: {err})"
            ) from None
        if fld.checksum() != meta.get("checksum"):
            raise ValueError(f"{path}: checksum mismatch (corrupted TL field)")
        return fld
