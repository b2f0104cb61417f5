"""The numbers the episode figure draws, computed from a record (no matplotlib here).

Carrier-target ranges, the stage cost the carrier would have had at every depth (the depth
panel's colour strip), the TMA 2-sigma ellipses and which of them are drawn, cell edges for
``pcolormesh``, and every panel's axis limits (:func:`episode_layout`), computed once from the
whole record (and its reference) so that the frames of an animation do not jump.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bot_env.record import EpisodeRecord
from bot_env.validation import as_int
from bot_env.world import World

ELLIPSES_PER_EPISODE = 8  # default number of TMA 2-sigma ellipses along a whole track
TOP_VIEW_ASPECT = 0.95  # height / width of the top view's square-km box (equal axes)
COST_HEADROOM = 0.55  # free space above the costs for the legend, as a share of their span


def cost_by_depth(record: EpisodeRecord, world: World, depths: np.ndarray) -> np.ndarray | None:
    """Stage cost (dB) at each depth, at each recorded time's carrier position and targets.

    Parameters
    ----------
    record : EpisodeRecord
        The episode (its carrier's horizontal positions and its true targets).
    world : World
        The world of its scenario.
    depths : np.ndarray, shape (Z,) or (Z, T)
        Carrier depths (m): the same at every time, or one column per time.

    Returns
    -------
    np.ndarray of shape (Z, T), or None
        ``cost[i, t]``: the stage cost had the carrier been at depth ``depths[i]`` at time
        ``t`` (at its recorded horizontal position). None for the detect-and-hide cost in an
        ocean without reciprocity (C^S at every depth would need one PyRAM run per depth).
    """
    sc = record.scenario
    r = ranges_m(record)
    z = np.asarray(depths, dtype=float)
    z = z[:, None] if z.ndim == 1 else z
    cw = np.stack([f.tl(r[None, :, k], z) for k, f in enumerate(world.cw_fields)], axis=-1)
    if sc.cost.kind == "detection":
        cs = np.zeros_like(cw)  # not part of the cost
    elif world.cs_fields is not None:
        cs = np.stack([f.tl(r[None, :, k], z) for k, f in enumerate(world.cs_fields)], axis=-1)
    else:
        return None
    return np.asarray(sc.cost.stage_cost(cw, cs))


def ranges_m(record: EpisodeRecord) -> np.ndarray:
    """Carrier-target horizontal ranges (m), shape (T, K)."""
    c, w = record.carrier, record.targets
    return np.hypot(w[:, :, 0] - c[:, None, 0], w[:, :, 2] - c[:, None, 1])


def cell_edges(centres: np.ndarray, step: float) -> np.ndarray:
    """Cell edges around increasing centres (half-way between, half a step beyond the ends)."""
    c = np.asarray(centres, dtype=float)
    if c.size == 1:
        return np.array([c[0] - step / 2, c[0] + step / 2])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])


def ellipse_points(mean_xy: np.ndarray, cov_xy: np.ndarray, n_sigma: float = 2.0) -> np.ndarray:
    """Boundary of the n-sigma ellipse of a 2-D Gaussian, shape (64, 2)."""
    vals, vecs = np.linalg.eigh(0.5 * (cov_xy + cov_xy.T))
    theta = np.linspace(0.0, 2.0 * np.pi, 64)
    circle = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    return mean_xy + n_sigma * (circle * np.sqrt(np.clip(vals, 0.0, None))) @ vecs.T


def ellipse_times(record: EpisodeRecord, n: int, every: int) -> list[tuple[int, int]]:
    """The (time, target) pairs whose TMA 2-sigma ellipse is drawn among the first ``n`` times.

    Every ``every``-th recorded time and the latest one (``n - 1``), for each target whose
    estimate and covariance are finite then. Empty without TMA.
    """
    if record.tma_mean is None or record.tma_cov is None:
        return []
    out = []
    for i in range(n):
        if i % every and i != n - 1:
            continue
        for k in range(record.n_targets):
            if np.isfinite(record.tma_mean[i, k]).all() and np.isfinite(record.tma_cov[i, k]).all():
                out.append((i, k))
    return out


def padded_span(values: np.ndarray, margin: float, floor: float) -> tuple[float, float]:
    """(lo, hi) of the finite values widened by ``margin`` of their span (at least ``floor``)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    lo, hi = (float(v.min()), float(v.max())) if v.size else (0.0, 1.0)
    pad = max(margin * (hi - lo), floor)
    return lo - pad, hi + pad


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
    return EpisodeLayout(
        xy_km=_top_view_box(record, both),
        time_min=(float(t[0]) - dt / 2, float(t[-1]) + dt / 2),
        max_depth=_max_depth(world, both),
        ranges_km=_range_windows(world, both),
        cost_db=_cost_limits(record, reference, per_target),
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
    near = (
        np.isfinite(ex)
        & np.isfinite(ey)
        & (ex > box_x[0] - 0.25 * wx)
        & (ex < box_x[1] + 0.25 * wx)
        & (ey > box_y[0] - 0.25 * wy)
        & (ey < box_y[1] + 0.25 * wy)
    )
    return ex[near], ey[near]


def _max_depth(world: World, both: list[EpisodeRecord]) -> float:
    """Deepest depth drawn (m): the limits, the targets and the tracks, 50 m below."""
    deepest = max(
        world.limits.max_depth,
        float(np.max(world.target_depths)),
        *(float(np.max(r.carrier[:, 2])) for r in both),
    )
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
