"""What the episode figure is given, checked: the record, the reference run, the world, the size.

Every check raises a :class:`~bot_env.validation.ConfigError` that names the argument, what it
got and what is allowed, before anything is drawn.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from bot_env.record import EpisodeRecord
from bot_env.validation import as_float, fail
from bot_env.world import World


@dataclass(frozen=True)
class ReferenceRun:
    """The compared run: its stage costs, and its record when one was given.

    Attributes
    ----------
    cost : np.ndarray, shape (T,)
        Stage costs (dB), NaN where unknown.
    record : EpisodeRecord or None
        Its record (track, depth), or None when only its costs were given.
    """

    cost: np.ndarray
    record: EpisodeRecord | None

    @classmethod
    def from_checked(cls, checked: EpisodeRecord | np.ndarray | None) -> ReferenceRun | None:
        """The run of :func:`check_reference`'s result (None without a reference)."""
        if isinstance(checked, EpisodeRecord):
            return cls(cost=checked.cost, record=checked)
        if checked is not None:
            return cls(cost=checked, record=None)
        return None


def check_record(record: Any, name: str = "record") -> EpisodeRecord:
    """``record`` if it is a consistent EpisodeRecord, else a ConfigError saying what is wrong.

    Parameters
    ----------
    record : Any
        The value to check.
    name : str
        Its name in the error message.

    Raises
    ------
    ConfigError
        If ``record`` is not an EpisodeRecord, or its arrays do not have the shapes of its
        scenario (T recorded times, K targets).
    """
    if not isinstance(record, EpisodeRecord):
        raise fail(
            name,
            type(record).__name__,
            "an EpisodeRecord (env.unwrapped.privileged().episode_record(), or "
            "EpisodeRecord.load(path))",
        )
    t, k = record.n_times, record.scenario.n_targets
    shapes = {"carrier": (t, 3), "targets": (t, k, 4), "cost": (t,), "cw": (t, k), "cs": (t, k)}
    shapes["controlled"] = (t,)
    if record.tma_mean is not None:
        shapes["tma_mean"] = (t, k, 5)
    if record.tma_cov is not None:
        shapes["tma_cov"] = (t, k, 5, 5)
    for field, shape in shapes.items():
        got = np.shape(getattr(record, field))
        if got != shape:
            raise fail(
                f"{name}.{field}",
                f"shape {got}",
                f"{shape} ({t} recorded times, {k} target(s) of scenario "
                f"{record.scenario.name!r}): a record made by the env or EpisodeRecord.load",
            )
    if t == 0:
        raise fail(f"{name}.time_s", "no recorded time", "at least one recorded time")
    return record


def check_reference(reference: Any, record: EpisodeRecord) -> EpisodeRecord | np.ndarray:
    """``reference`` checked against ``record``: a record of the same episode, or its costs.

    Parameters
    ----------
    reference : EpisodeRecord or array_like
        Another agent's run of the drawn episode: its record (same scenario, seed and
        recorded times, e.g. the oracle on the seed of the drawn episode), or its stage costs
        (dB), shape ``(T,)`` (one per recorded time) or ``(N,)`` (one per controlled step,
        :meth:`EpisodeRecord.controlled_costs`).
    record : EpisodeRecord
        The drawn episode.

    Returns
    -------
    EpisodeRecord or np.ndarray
        The record, or the costs as a float array of shape (T,) (NaN at the uncontrolled
        times when controlled costs were given).

    Raises
    ------
    ConfigError
        For a record of another scenario, seed or length, or costs of another length or not
        finite.
    """
    if not isinstance(reference, EpisodeRecord):
        return _check_reference_costs(reference, record)
    ref = check_record(reference, "reference")
    want = f"a record of the same episode as the drawn one (scenario {record.scenario.name!r}"
    want += f", seed {record.seed}, {record.n_times} recorded times)"
    specs = (ref.scenario.spec, record.scenario.spec)
    same_spec = not all(specs) or specs[0] == specs[1]  # a hand-built scenario has no spec
    if ref.scenario.name != record.scenario.name or not same_spec:
        raise fail("reference", f"scenario {ref.scenario.name!r}", want)
    if ref.n_times != record.n_times or not np.array_equal(ref.time_s, record.time_s):
        raise fail("reference", f"{ref.n_times} recorded times", want)
    if ref.seed != record.seed:
        raise fail("reference", f"seed {ref.seed}", want)
    return ref


def _check_reference_costs(reference: Any, record: EpisodeRecord) -> np.ndarray:
    n_t, n_c = record.n_times, int(record.controlled.sum())
    allowed = (
        f"an EpisodeRecord of the same episode, or its stage costs (dB): {n_t} values (one "
        f"per recorded time) or {n_c} (one per controlled step)"
    )
    try:
        cost = np.asarray(reference, dtype=float)
    except (TypeError, ValueError):
        raise fail("reference", type(reference).__name__, allowed) from None
    if cost.ndim != 1 or cost.size not in (n_t, n_c):
        raise fail("reference", f"shape {cost.shape}", allowed)
    if not np.isfinite(cost).all():
        raise fail("reference", "non-finite costs", allowed)
    if cost.size == n_t:
        return cost
    full = np.full(n_t, np.nan)
    full[record.controlled] = cost
    return full


def check_world(world: Any, record: EpisodeRecord) -> World:
    """``world`` if it is the World of the record's scenario; built from the record when None.

    Raises
    ------
    ConfigError
        For anything else than None or a World of the record's scenario.
    """
    if world is None:
        return World(record.scenario)
    if not isinstance(world, World) or world.scenario.name != record.scenario.name:
        got = type(world).__name__
        if isinstance(world, World):
            got = f"the world of scenario {world.scenario.name!r}"
        raise fail(
            "world", got, f"None or the World of the record's scenario {record.scenario.name!r}"
        )
    return world


def check_figsize(figsize: Any) -> tuple[float, float]:
    """``figsize`` as (width, height) in inches, each in (0, 100], or ``ConfigError``."""
    if not isinstance(figsize, (tuple, list)) or len(figsize) != 2:
        raise fail("figsize", figsize, "(width, height) in inches")
    w = as_float(figsize[0], "figsize[0]", gt=0.0, le=100.0, unit="inches")
    h = as_float(figsize[1], "figsize[1]", gt=0.0, le=100.0, unit="inches")
    return w, h
