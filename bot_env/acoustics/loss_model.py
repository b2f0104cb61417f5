"""Transmission loss between any two depths: a family of PyRAM fields built on demand.

:class:`TransmissionLossModel` keeps one field per source depth (computed on first use, then
cached on disk and in memory) and answers ``loss(source_depth, receiver_depth, range)``. In a
range-independent ocean acoustic reciprocity holds, ``TL(z1 -> z2, r) = TL(z2 -> z1, r)``
(Jensen et al. 2011, section 2.3): a query whose source depth varies but whose receiver depth
is fixed is answered from the receiver depth's field (PyRAM agrees with itself on this:
``tests/bot_env/acoustics/test_loss_model.py``).
"""

from __future__ import annotations

import logging
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from bot_env.acoustics.cache import FieldCache, field_key
from bot_env.acoustics.field import TLField
from bot_env.acoustics.pyram_solver import (
    FIELD_ALGORITHM_VERSION,
    check_field_request,
    compute_field,
    pyram_version,
)
from bot_env.acoustics.run_estimate import field_cost, human_seconds
from bot_env.acoustics.settings import FieldGrid, SolverSettings
from bot_env.ocean import Ocean, load_ocean

LOG = logging.getLogger("bot_env")

DEPTH_KEY_DECIMALS = 2  # source depths equal to 1 cm share a field


class TransmissionLossModel:
    """TL (dB) between depths at one frequency in one ocean.

    Parameters
    ----------
    ocean : Ocean or str
        The ocean, or the name / path of one.
    frequency : float
        Frequency (Hz).
    grid : FieldGrid, optional
        Output grid of every field.
    settings : SolverSettings, optional
        PyRAM settings.
    cache : FieldCache, None or False
        Disk cache (default: ``FieldCache()`` at ``$BOT_ENV_CACHE_DIR``); ``False`` disables it.
    use_reciprocity : bool, optional
        Answer varying-source queries from the receiver's field. Default: True exactly when the
        ocean is range-independent (reciprocity does not hold across a sloping floor).
    """

    def __init__(
        self,
        ocean: Ocean | str,
        frequency: float,
        grid: FieldGrid | None = None,
        settings: SolverSettings | None = None,
        cache: FieldCache | bool | None = None,
        use_reciprocity: bool | None = None,
        compute: Callable[..., TLField] = compute_field,
    ) -> None:
        self.ocean = load_ocean(ocean)
        self.frequency, _ = check_field_request(self.ocean, frequency, 1e-3)
        self.grid = grid or FieldGrid()
        self.settings = settings or SolverSettings()
        if cache is None or cache is True:
            cache = FieldCache()
        self.cache: FieldCache | None = cache or None
        if use_reciprocity and not self.ocean.is_range_independent:
            raise ValueError(
                "use_reciprocity: got True; allowed: only for a range-independent ocean "
                f"(ocean {self.ocean.name!r} has a sloping floor)"
            )
        reciprocal = self.ocean.is_range_independent if use_reciprocity is None else use_reciprocity
        self.use_reciprocity = bool(reciprocal)
        self._compute = compute
        self._fields: dict[float, TLField] = {}

    def key_parts(self, source_depth: float) -> dict[str, Any]:
        """Everything that determines the field for ``source_depth`` (what its key hashes)."""
        return {
            "ocean": self.ocean.key(),
            "frequency": self.frequency,
            "source_depth": round(float(source_depth), DEPTH_KEY_DECIMALS),
            "grid": self.grid.to_dict(),
            "settings": self.settings.to_dict(),
            "pyram": pyram_version(),
            "algorithm": FIELD_ALGORITHM_VERSION,
        }

    def key(self, source_depth: float) -> str:
        """Cache key of the field for ``source_depth``."""
        return field_key(self.key_parts(source_depth))

    def field(self, source_depth: float) -> TLField:
        """The field of a source at ``source_depth`` (m): from memory, disk, or PyRAM."""
        _, zs = check_field_request(self.ocean, self.frequency, source_depth)
        zs = round(zs, DEPTH_KEY_DECIMALS)
        fld = self._fields.get(zs)
        if fld is None:

            def compute() -> TLField:
                return self._logged_compute(zs)

            if self.cache is None:
                fld = compute()
            else:
                parts = self.key_parts(zs)
                fld = self.cache.get_or_compute(field_key(parts), compute, request=parts)
            self._fields[zs] = fld
        return fld

    def _logged_compute(self, source_depth: float) -> TLField:
        """Compute one field, saying so (and its estimated time) on the ``bot_env`` logger."""
        where = f"ocean {self.ocean.name!r}, {self.frequency:g} Hz, source at {source_depth:g} m"
        seconds = self.estimated_seconds()
        estimate = f"; estimated {seconds:.0f} s on a quiet core" if seconds else ""
        LOG.info("bot_env: computing the TL field (%s) with PyRAM%s", where, estimate)
        t0 = time.perf_counter()
        fld = self._compute(self.ocean, self.frequency, source_depth, self.grid, self.settings)
        LOG.info("bot_env: TL field (%s) done in %.1f s", where, time.perf_counter() - t0)
        return fld

    def has_field(self, source_depth: float) -> bool:
        """Whether the field of ``source_depth`` is in memory or in the disk cache already."""
        zs = round(float(source_depth), DEPTH_KEY_DECIMALS)
        if zs in self._fields:
            return True
        return self.cache is not None and self.cache.path_for(self.key(zs)).exists()

    def estimated_seconds(self) -> float:
        """PyRAM's estimated time for one field of this model on a quiet core (0 if unknown)."""
        try:
            return float(field_cost(self.ocean, self.frequency, self.grid, self.settings).seconds)
        except Exception:  # an estimate must never stop a computation
            return 0.0

    def loss(
        self,
        source_depth: np.ndarray | float,
        receiver_depth: np.ndarray | float,
        range_m: np.ndarray | float,
    ) -> np.ndarray:
        """TL (dB) from sources at ``source_depth`` to receivers at ``receiver_depth``.

        Parameters
        ----------
        source_depth, receiver_depth, range_m : array_like
            Depths (m) and horizontal ranges (m), broadcast together.

        Returns
        -------
        np.ndarray
            Loss in dB, of the broadcast shape. Each distinct source depth (to 1 cm) costs one
            field; with reciprocity a single receiver depth costs one field whatever the sources.
        """
        zs, zr, r = np.broadcast_arrays(
            np.asarray(source_depth, dtype=float),
            np.asarray(receiver_depth, dtype=float),
            np.asarray(range_m, dtype=float),
        )
        src_unique = np.unique(np.round(zs, DEPTH_KEY_DECIMALS))
        if src_unique.size > 1 and self.use_reciprocity:
            rcv_unique = np.unique(np.round(zr, DEPTH_KEY_DECIMALS))
            if rcv_unique.size < src_unique.size:
                zs, zr = zr, zs  # reciprocity: swap the roles of source and receiver
                src_unique = rcv_unique
        if src_unique.size == 1:
            return self.field(float(src_unique[0])).tl(r, zr)
        out = np.empty(zs.shape)
        rounded = np.round(zs, DEPTH_KEY_DECIMALS)
        for z in src_unique:
            sel = rounded == z
            out[sel] = self.field(float(z)).tl(r[sel], zr[sel])
        return out


def build_fields(
    requests: Sequence[tuple[TransmissionLossModel, float]], progress: bool | None = None
) -> list[TLField]:
    """The fields of ``(model, source_depth)`` requests, in order; the missing ones computed first.

    When fields are missing (not in memory nor in the disk cache), one line on stderr says
    what is computed (how many fields, the ocean, frequencies and source depths) and PyRAM's
    estimated total time (:func:`missing_fields_line`); then the fields are computed under one
    tqdm bar titled with their number and that estimate; the ``bot_env`` logger's lines go
    through the bar. Fields that all come from the cache print nothing.

    Parameters
    ----------
    requests : sequence of (TransmissionLossModel, float)
        Models and source depths (m).
    progress : bool or None
        True: the line and the bar; None: the line, and the bar only on a terminal (tqdm's
        ``disable=None``); False: neither (tests, callers with their own report).
    """
    missing: list[tuple[TransmissionLossModel, float]] = []
    seen: set[tuple[int, float]] = set()
    for model, z in requests:
        key = (id(model), round(float(z), DEPTH_KEY_DECIMALS))
        if key not in seen and not model.has_field(z):
            seen.add(key)
            missing.append((model, float(z)))
    if missing and progress is not False:
        from tqdm.auto import tqdm
        from tqdm.contrib.logging import logging_redirect_tqdm

        tqdm.write(missing_fields_line(missing), file=sys.stderr)
        seconds = sum(m.estimated_seconds() for m, _ in missing)
        desc = f"TL fields to compute: {len(missing)}, about {seconds:.0f} s on a quiet core"
        with logging_redirect_tqdm(loggers=[LOG]):
            bar = tqdm(
                missing, desc=desc, unit="field", disable=None if progress is None else False
            )
            for model, z in bar:
                bar.set_postfix_str(f"{model.ocean.name} {model.frequency:g} Hz, source {z:g} m")
                model.field(z)
    return [model.field(z) for model, z in requests]


def missing_fields_line(missing: Sequence[tuple[TransmissionLossModel, float]]) -> str:
    """The one line said before computing ``missing`` fields: what, where, and how long.

    Parameters
    ----------
    missing : sequence of (TransmissionLossModel, float)
        The fields to compute: models and source depths (m), each pair once.

    Returns
    -------
    str
        E.g. ``bot_env: computing 4 TL fields with PyRAM (not in the TL cache /c/tl): ocean
        'munk' at 100 Hz from sources at 50 and 150 m, at 300 Hz from sources at 50 and 150 m;
        about 25 s on a quiet core (2-3 times that on a busy machine), then cached for later
        runs``.
    """
    by_ocean: dict[str, dict[float, list[float]]] = {}
    caches = {str(m.cache.root) for m, _ in missing if m.cache is not None}
    for model, z in missing:
        depths = by_ocean.setdefault(model.ocean.name, {}).setdefault(model.frequency, [])
        depths.append(z)
    parts = []
    for ocean, freqs in by_ocean.items():
        at = ", ".join(
            f"at {hz:g} Hz from source{'s' if len(zs) > 1 else ''} at {_and(zs)} m"
            for hz, zs in sorted(freqs.items())
        )
        parts.append(f"ocean {ocean!r} {at}")
    seconds = sum(m.estimated_seconds() for m, _ in missing)
    about = f"about {human_seconds(seconds)}" if seconds >= 1 else "under 1 s"
    estimate = (
        f"{about} on a quiet core (2-3 times that on a busy machine)"
        if seconds > 0
        else "time unknown"
    )
    n = len(missing)
    where = (
        f"not in the TL cache {', '.join(sorted(caches))}"
        if caches
        else "no TL cache: computed every time"
    )
    later = ", then cached for later runs" if caches else ""
    return (
        f"bot_env: computing {n} TL field{'s' if n > 1 else ''} with PyRAM ({where}): "
        f"{'; '.join(parts)}; {estimate}{later}"
    )


def _and(values: Sequence[float]) -> str:
    """``"50"``, ``"50 and 150"``, ``"50, 100 and 150"`` (sorted, ``%g``)."""
    text = [f"{v:g}" for v in sorted(values)]
    return text[0] if len(text) == 1 else f"{', '.join(text[:-1])} and {text[-1]}"
