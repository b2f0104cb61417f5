"""The episode figure's axis limits, computed once from the whole record (and its reference).

Also when only the first ``upto`` times are drawn, so that the frames of an animation do not
jump (:class:`EpisodeLayout`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bot_env.record import EpisodeRecord
from bot_env.render.quantities import cost_by_depth, padded_span, ranges_m
from bot_env.validation import as_int
from bot_env.world import World

ELLIPSES_PER_EPISODE = 8  # default number of TMA 2-sigma ellipses along a whole track
TOP_VIEW_ASPECT = 0.95  # height / width of the top view's square-km box (equal axes)
COST_HEADROOM = 0.55  # free space above the costs for the legend, as a share of their span
STRIP_STEP_DB = 5.0  # the depth strip's colour limits are rounded out to this step (dB)


@dataclass(frozen=True)
class EpisodeLayout:
    """The whole episode's axis limits and marks (the same in every frame of an animation).

    Attributes
    ----------
    xy_km : ((float, float), (float, float))
        Top-view x and y limits (km), of aspect ``TOP_VIEW_ASPECT``.
    time_min : (float, float)
        Time axis limits (min).
    max_depth : float
        Deepest depth drawn (m).
    ranges_km : tuple of (float, float)
        Per target, the range window (km) of its TL panels: contains every carrier-target
        range of the record (and the reference).
    cost_db : (float, float)
        Cost axis limits (dB).
    depth_cost_db : (float, float)
        Colour limits (stage cost, dB) of the depth panel's strip: the costs it shows over the
        whole record (without a strip, the carrier's costs), rounded out to
        ``STRIP_STEP_DB``.
    prefix_end_min : float or None
        End (min) of the filtering-only prefix; None without one.
    ellipse_every : int
        A TMA ellipse every this many recorded times.
    per_target_cw : bool
        The cost panel also draws each target's received C^W.
    """

    xy_km: tuple[tuple[float, float], tuple[float, float]]
    time_min: tuple[float, float]
    max_depth: float
    ranges_km: tuple[tuple[float, float], ...]
    cost_db: tuple[float, float]
    depth_cost_db: tuple[float, float]
    prefix_end_min: float | None
    ellipse_every: int
    per_target_cw: bool


def episode_layout(
    record: EpisodeRecord,
    world: World,
    reference: EpisodeRecord | np.ndarray | None = None,
    ellipse_every: int | None = None,
) -> EpisodeLayout:
    """The axis limits of :func:`~bot_env.render.episode.draw_episode` for a whole record.

    Parameters
    ----------
    record : EpisodeRecord
        The episode.
    world : World
        Its world (fields, operating limits).
    reference : EpisodeRecord or np.ndarray of shape (T,), optional
        The compared run (:func:`~bot_env.render.checks.check_reference`'s result); its
        track, depth and costs are inside the limits too.
    ellipse_every : int, optional
        A TMA ellipse every this many recorded times; default about ``ELLIPSES_PER_EPISODE``
        along the record.
    """
    sc = record.scenario
    ref_rec = reference if isinstance(reference, EpisodeRecord) else None
    both = [record] if ref_rec is None else [record, ref_rec]
    dt = sc.time_step / 60.0
    t = record.time_s / 60.0
    per_target = sc.n_targets > 1 or sc.cost.kind != "detection"
    if ellipse_every is None:
        ellipse_every = max(1, record.n_times // ELLIPSES_PER_EPISODE)
    max_depth = _max_depth(world, both)
    return EpisodeLayout(
        xy_km=_top_view_box(record, both),
        time_min=(float(t[0]) - dt / 2, float(t[-1]) + dt / 2),
        max_depth=max_depth,
        ranges_km=_range_windows(world, both),
        cost_db=_cost_limits(record, reference, per_target),
        depth_cost_db=_strip_limits(record, world, max_depth),
        prefix_end_min=_prefix_end(record, t),
        ellipse_every=as_int(ellipse_every, "ellipse_every", ge=1),
        per_target_cw=per_target,
    )


def _top_view_box(
    record: EpisodeRecord, both: list[EpisodeRecord]
) -> tuple[tuple[float, float], tuple[float, float]]:
    """The top view's limits (km): every track and the TMA estimates near them, padded."""
    xs = [r.carrier[:, 0] for r in both] + [record.targets[:, :, 0].ravel()]
    ys = [r.carrier[:, 1] for r in both] + [record.targets[:, :, 2].ravel()]
    box_x = padded_span(np.concatenate(xs), 0.0, 0.0)
    box_y = padded_span(np.concatenate(ys), 0.0, 0.0)
    if record.tma_mean is not None:  # estimates near the truth (not a diverged track's)
        ex, ey = _estimates_near(record.tma_mean, box_x, box_y)
        xs.append(ex)
        ys.append(ey)
    x_km, y_km = np.concatenate(xs) / 1e3, np.concatenate(ys) / 1e3
    span = max(float(np.ptp(x_km)), float(np.ptp(y_km)), 1.0)
    return _aspect_box(padded_span(x_km, 0.0, 0.06 * span), padded_span(y_km, 0.0, 0.06 * span))


def _estimates_near(
    tma_mean: np.ndarray, box_x: tuple[float, float], box_y: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """The TMA estimates' x and y (m) within a quarter of the box's size around the box."""
    ex, ey = tma_mean[:, :, 0].ravel(), tma_mean[:, :, 2].ravel()
    wx, wy = box_x[1] - box_x[0], box_y[1] - box_y[0]
    near = np.isfinite(ex) & np.isfinite(ey)
    near &= (ex > box_x[0] - 0.25 * wx) & (ex < box_x[1] + 0.25 * wx)
    near &= (ey > box_y[0] - 0.25 * wy) & (ey < box_y[1] + 0.25 * wy)
    return ex[near], ey[near]


def _max_depth(world: World, both: list[EpisodeRecord]) -> float:
    """Deepest depth drawn (m): the limits, the targets and the tracks, 50 m below."""
    tracks = [float(np.max(r.carrier[:, 2])) for r in both]
    deepest = max(world.limits.max_depth, float(np.max(world.target_depths)), *tracks)
    return min(world.cw_fields[0].max_depth, deepest + 50.0)


def _range_windows(world: World, both: list[EpisodeRecord]) -> tuple[tuple[float, float], ...]:
    """Per target, the range window (km) of its TL panels (from the source unless far off)."""
    ranges = []
    for k, f in enumerate(world.cw_fields):
        r_km = np.concatenate([ranges_m(r)[:, k] for r in both]) / 1e3
        rmin, rmax = float(r_km.min()), float(r_km.max())
        pad = max(0.5, 0.06 * rmax)
        lo = 0.0 if rmin < 0.5 * rmax else rmin - pad  # from the source, unless far off
        ranges.append((lo, min(f.max_range / 1e3, rmax + pad)))
    return tuple(ranges)


def _cost_limits(
    record: EpisodeRecord, reference: EpisodeRecord | np.ndarray | None, per_target: bool
) -> tuple[float, float]:
    """Cost axis limits (dB): every drawn cost, with ``COST_HEADROOM`` above for the legend."""
    costs = [record.cost] + ([record.cw.ravel()] if per_target else [])
    if isinstance(reference, EpisodeRecord):
        costs.append(reference.cost)
    elif reference is not None:
        costs.append(np.asarray(reference, dtype=float))
    lo, hi = padded_span(np.concatenate(costs), 0.05, 0.5)
    return (lo, hi + COST_HEADROOM * (hi - lo))  # head room for the legend


def strip_depths(world: World, max_depth: float) -> np.ndarray:
    """The depths (m) of the depth panel's strip: the fields' depth step from 0 to ``max_depth``."""
    dz = world.cw_fields[0].depth_step
    return np.arange(0.0, max_depth + dz, dz)


def _strip_limits(record: EpisodeRecord, world: World, max_depth: float) -> tuple[float, float]:
    """The depth strip's colour limits (dB): its costs' span, rounded out to ``STRIP_STEP_DB``."""
    strip = cost_by_depth(record, world, strip_depths(world, max_depth))
    values = record.cost if strip is None else strip
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    lo, hi = (float(v.min()), float(v.max())) if v.size else (0.0, 1.0)
    lo = STRIP_STEP_DB * np.floor(lo / STRIP_STEP_DB)
    hi = max(STRIP_STEP_DB * np.ceil(hi / STRIP_STEP_DB), lo + STRIP_STEP_DB)
    return (float(lo), float(hi))


def _prefix_end(record: EpisodeRecord, t: np.ndarray) -> float | None:
    """End (min) of the filtering-only prefix, half-way to the first controlled time."""
    controlled = np.flatnonzero(record.controlled)
    first = int(controlled[0]) if controlled.size else record.n_times  # first controlled time
    if first < 2:  # at most the initial time: no filtering-only prefix (as in scenarios 3-4)
        return None
    return float(t[first - 1] + 0.5 * (t[first] - t[first - 1]) if first < len(t) else t[-1])


def _aspect_box(
    x: tuple[float, float], y: tuple[float, float]
) -> tuple[tuple[float, float], tuple[float, float]]:
    """The limits widened about their centres to height / width = ``TOP_VIEW_ASPECT``."""
    w, h = x[1] - x[0], y[1] - y[0]
    if h < TOP_VIEW_ASPECT * w:
        c, h = 0.5 * (y[0] + y[1]), TOP_VIEW_ASPECT * w
        y = (c - h / 2, c + h / 2)
    else:
        c, w = 0.5 * (x[0] + x[1]), h / TOP_VIEW_ASPECT
        x = (c - w / 2, c + w / 2)
    return x, y
