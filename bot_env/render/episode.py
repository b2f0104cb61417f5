"""Drawing an episode from its record, around the story: which depth, what it heard, at what cost.

Everything is drawn from an :class:`~bot_env.record.EpisodeRecord` and the world's TL fields
(:class:`~bot_env.world.World`, rebuilt from the record's scenario if not given): an episode
can be drawn after it ran, in another process, or from a saved record. Another agent's run of
the same episode (``reference``, e.g. the oracle's record, or just its stage costs) can be
drawn beside it.

Panels of :func:`draw_episode`, left to right:

* **top view** (x east, y north, km): the carrier's track (dots: the controlled steps), every
  target's true track, the TMA estimates with their 2-sigma position ellipses along the track
  (every ``ellipse_every`` recorded times; the latest one bold), start (square) and end (circle)
  markers, the reference's track dashed. The legend is under the panel, never over a track.
* **depth vs time**: the carrier's depth (white) over the stage cost that every depth would
  have had at the carrier's horizontal position and time (the true targets; for one target
  and the detection cost this is its C^W). The colour under the white line is the cost the
  carrier received; above and below it, what the other depths offered at that moment: the
  reader sees whether the carrier sat in the low-loss duct and how the duct moved as the range
  changed. Operating limits dotted, the reference's depth dashed, the end of the
  filtering-only prefix a vertical dash-dot line.
* **cost vs time** (sharing the time axis): the stage cost the carrier received, the
  reference's (dashed), the received C^W of each target when the cost is not simply one
  target's C^W (two targets, or detect and hide); the filtering-only prefix of scenarios 3-4
  shaded (its costs are not scored). The title gives the mean costs over the controlled steps.
* **TL panels**: every target's C^W field (target as source, at its tonal frequency) with the
  carrier's (range, depth) track; with the detect-and-hide cost (and reciprocity), also each
  target's C^S field (the carrier heard at the target: the field of a source at the target's
  depth at the carrier's frequency, read at the carrier's range and depth). The range axis is
  zoomed to the carrier-target ranges of the episode plus a margin, the depth axis to the
  operating depths.

One colour scale (TL and cost in dB, the paper's: dark red loud, dark blue quiet) serves the
depth strip and the fields. Axis limits come from the whole record (and the reference), also
when only its first ``upto`` times are drawn: the frames of an animation do not jump.

Matplotlib is imported lazily (inside the functions).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from bot_env.record import EpisodeRecord
from bot_env.render.diagram import draw_tl_diagram
from bot_env.render.style import (
    CARRIER_COLOR,
    DEFAULT_TL_RANGE_DB,
    PREFIX_COLOR,
    REFERENCE_COLOR,
    TARGET_COLORS,
    TL_CMAP,
)
from bot_env.validation import as_float, as_int, fail
from bot_env.world import World

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.colorbar import Colorbar
    from matplotlib.figure import Figure

DEFAULT_FIGSIZE = (13.0, 5.4)  # inches: 1040 x 432 px at the report's 80 dpi
ELLIPSES_PER_EPISODE = 8  # default number of TMA 2-sigma ellipses along a whole track
TOP_VIEW_ASPECT = 0.95  # height / width of the top view's square-km box (equal axes)
COST_HEADROOM = 0.55  # free space above the costs for the legend, as a share of their span


@dataclass(frozen=True)
class EpisodeFigure:
    """The figure of :func:`draw_episode` and its named panels.

    Attributes
    ----------
    figure : matplotlib.figure.Figure
    top_view : matplotlib.axes.Axes
        x east / y north (km): the tracks, TMA estimates and ellipses.
    depth_panel : matplotlib.axes.Axes
        Carrier depth (m) against time (min) over the stage cost of every depth.
    cost_panel : matplotlib.axes.Axes
        Stage cost (dB) against time (min), sharing the depth panel's time axis.
    tl_panels : tuple of matplotlib.axes.Axes
        One per target: its C^W field (range in km, depth in m) with the carrier's track.
    cs_panels : tuple of matplotlib.axes.Axes
        One per target with the detect-and-hide cost (its C^S field), else empty.
    colorbar : matplotlib.colorbar.Colorbar
        The shared TL / cost scale (dB) of the depth strip and the fields.
    """

    figure: Figure
    top_view: Axes
    depth_panel: Axes
    cost_panel: Axes
    tl_panels: tuple[Axes, ...]
    cs_panels: tuple[Axes, ...]
    colorbar: Colorbar

    @property
    def target_diagram(self) -> Axes:
        """The first target's C^W panel (the figure's former ``target_diagram``)."""
        return self.tl_panels[0]


@dataclass(frozen=True)
class _Reference:
    """The compared run: its stage costs, and its record when one was given."""

    cost: np.ndarray  # (T,) dB, NaN where unknown
    record: EpisodeRecord | None


# ---------------------------------------------------------------- validation
def check_record(record: Any, name: str = "record") -> EpisodeRecord:
    """``record`` if it is a consistent EpisodeRecord, else a ConfigError saying what is wrong.

    Parameters
    ----------
    record : Any
        The value to check.
    name : str
        Its name in the error message.

    Returns
    -------
    EpisodeRecord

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
    shapes = {
        "carrier": (t, 3),
        "targets": (t, k, 4),
        "cost": (t,),
        "cw": (t, k),
        "cs": (t, k),
        "controlled": (t,),
    }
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
    same_spec = (
        not ref.scenario.spec
        or not record.scenario.spec
        or ref.scenario.spec == record.scenario.spec
    )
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


def _check_world(world: Any, record: EpisodeRecord) -> World:
    if world is None:
        return World(record.scenario)
    if not isinstance(world, World) or world.scenario.name != record.scenario.name:
        got = (
            f"the world of scenario {world.scenario.name!r}"
            if isinstance(world, World)
            else type(world).__name__
        )
        raise fail(
            "world", got, f"None or the World of the record's scenario {record.scenario.name!r}"
        )
    return world


def _check_figsize(figsize: Any) -> tuple[float, float]:
    if not isinstance(figsize, (tuple, list)) or len(figsize) != 2:
        raise fail("figsize", figsize, "(width, height) in inches")
    w = as_float(figsize[0], "figsize[0]", gt=0.0, le=100.0, unit="inches")
    h = as_float(figsize[1], "figsize[1]", gt=0.0, le=100.0, unit="inches")
    return w, h


# ---------------------------------------------------------------- numbers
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


def _edges(centres: np.ndarray, step: float) -> np.ndarray:
    """Cell edges around increasing centres (half-way between, half a step beyond the ends)."""
    c = np.asarray(centres, dtype=float)
    if c.size == 1:
        return np.array([c[0] - step / 2, c[0] + step / 2])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])


def _ellipse_points(mean_xy: np.ndarray, cov_xy: np.ndarray, n_sigma: float = 2.0) -> np.ndarray:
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


def _span(values: np.ndarray, margin: float, floor: float) -> tuple[float, float]:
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
    """The axis limits of :func:`draw_episode` for a whole record (and its reference).

    Parameters
    ----------
    record : EpisodeRecord
        The episode.
    world : World
        Its world (fields, operating limits).
    reference : EpisodeRecord or np.ndarray of shape (T,), optional
        The compared run (:func:`check_reference`'s result).
    ellipse_every : int, optional
        A TMA ellipse every this many recorded times; default about ``ELLIPSES_PER_EPISODE``
        along the record.

    Returns
    -------
    EpisodeLayout
    """
    sc = record.scenario
    ref_rec = reference if isinstance(reference, EpisodeRecord) else None
    both = [record] if ref_rec is None else [record, ref_rec]
    xs = [r.carrier[:, 0] for r in both] + [record.targets[:, :, 0].ravel()]
    ys = [r.carrier[:, 1] for r in both] + [record.targets[:, :, 2].ravel()]
    box_x, box_y = _span(np.concatenate(xs), 0.0, 0.0), _span(np.concatenate(ys), 0.0, 0.0)
    if record.tma_mean is not None:  # estimates near the truth (not a diverged track's)
        ex, ey = record.tma_mean[:, :, 0].ravel(), record.tma_mean[:, :, 2].ravel()
        wx, wy = box_x[1] - box_x[0], box_y[1] - box_y[0]
        near = (
            np.isfinite(ex)
            & np.isfinite(ey)
            & (ex > box_x[0] - 0.25 * wx)
            & (ex < box_x[1] + 0.25 * wx)
            & (ey > box_y[0] - 0.25 * wy)
            & (ey < box_y[1] + 0.25 * wy)
        )
        xs.append(ex[near])
        ys.append(ey[near])
    x_km, y_km = np.concatenate(xs) / 1e3, np.concatenate(ys) / 1e3
    span = max(float(np.ptp(x_km)), float(np.ptp(y_km)), 1.0)
    xy = _aspect_box(_span(x_km, 0.0, 0.06 * span), _span(y_km, 0.0, 0.06 * span))
    dt = sc.time_step / 60.0
    t = record.time_s / 60.0
    deepest = max(
        world.limits.max_depth,
        float(np.max(world.target_depths)),
        *(float(np.max(r.carrier[:, 2])) for r in both),
    )
    max_depth = min(world.cw_fields[0].max_depth, deepest + 50.0)
    ranges = []
    for k, f in enumerate(world.cw_fields):
        r_km = np.concatenate([ranges_m(r)[:, k] for r in both]) / 1e3
        rmin, rmax = float(r_km.min()), float(r_km.max())
        pad = max(0.5, 0.06 * rmax)
        lo = 0.0 if rmin < 0.5 * rmax else rmin - pad  # from the source, unless far off
        ranges.append((lo, min(f.max_range / 1e3, rmax + pad)))
    per_target = sc.n_targets > 1 or sc.cost.kind != "detection"
    costs = [record.cost] + ([record.cw.ravel()] if per_target else [])
    if ref_rec is not None:
        costs.append(ref_rec.cost)
    elif reference is not None:
        costs.append(np.asarray(reference, dtype=float))
    lo, hi = _span(np.concatenate(costs), 0.05, 0.5)
    cost_db = (lo, hi + COST_HEADROOM * (hi - lo))  # head room for the legend
    controlled = np.flatnonzero(record.controlled)
    first = int(controlled[0]) if controlled.size else record.n_times  # first controlled time
    prefix_end = None
    if first >= 2:  # a filtering-only prefix (scenarios 3-4), not just the initial time
        prefix_end = float(
            t[first - 1] + 0.5 * (t[first] - t[first - 1]) if first < len(t) else t[-1]
        )
    if ellipse_every is None:
        ellipse_every = max(1, record.n_times // ELLIPSES_PER_EPISODE)
    return EpisodeLayout(
        xy_km=xy,
        time_min=(float(t[0]) - dt / 2, float(t[-1]) + dt / 2),
        max_depth=max_depth,
        ranges_km=tuple(ranges),
        cost_db=cost_db,
        prefix_end_min=prefix_end,
        ellipse_every=as_int(ellipse_every, "ellipse_every", ge=1),
        per_target_cw=per_target,
    )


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


# ---------------------------------------------------------------- the figure
def draw_episode(
    record: EpisodeRecord,
    world: World | None = None,
    *,
    upto: int | None = None,
    reference: EpisodeRecord | np.ndarray | None = None,
    label: str = "episode",
    reference_label: str = "reference",
    ellipse_every: int | None = None,
    figsize: tuple[float, float] = DEFAULT_FIGSIZE,
) -> EpisodeFigure:
    """Draw an episode (or its first ``upto`` recorded times) with fixed, whole-episode axes.

    Parameters
    ----------
    record : EpisodeRecord
        The episode.
    world : World, optional
        The world of the record's scenario (its TL fields); built from ``record.scenario``
        (fields from the cache) when None.
    upto : int, optional
        Number of recorded times to draw, in ``[1, record.n_times]`` (default: all): the
        figure shows the episode at recorded time ``upto - 1``, on the axes of the whole
        record (an animation's frames do not jump).
    reference : EpisodeRecord or array_like, optional
        Another agent's run of the same episode (e.g. the oracle's): its record (same
        scenario, seed and times; its track, depth and cost are drawn dashed) or only its
        stage costs in dB, shape (T,) or (number of controlled steps,) (drawn in the cost
        panel). See :func:`check_reference`.
    label, reference_label : str
        Names of the two in titles and legends (e.g. ``"mdp"`` and ``"oracle"``).
    ellipse_every : int, optional
        Draw a TMA 2-sigma ellipse every this many recorded times (and at the latest time);
        default: about ``ELLIPSES_PER_EPISODE`` along the whole record.
    figsize : (float, float)
        Figure size (inches).

    Returns
    -------
    EpisodeFigure

    Raises
    ------
    ConfigError
        If ``record`` (or ``reference``) is not a consistent EpisodeRecord, the reference is
        of another scenario, seed or length, ``upto`` or ``ellipse_every`` is out of range,
        ``world`` belongs to another scenario, or ``figsize`` is not two positive numbers.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    rec = check_record(record)
    n = rec.n_times if upto is None else as_int(upto, "upto", ge=1, le=rec.n_times)
    checked = None if reference is None else check_reference(reference, rec)
    ref = None
    if isinstance(checked, EpisodeRecord):
        ref = _Reference(cost=checked.cost, record=checked)
    elif checked is not None:
        ref = _Reference(cost=checked, record=None)
    world = _check_world(world, rec)
    figsize = _check_figsize(figsize)
    lay = episode_layout(rec, world, checked, ellipse_every)
    labels = (str(label), str(reference_label))
    hide = rec.scenario.cost.kind == "detect_and_hide" and world.cs_fields is not None
    k = rec.n_targets
    n_fields = k * (2 if hide else 1)

    fig = plt.figure(figsize=figsize, layout="constrained")
    grid = fig.add_gridspec(1, 3, width_ratios=[1.0, 1.2, 1.2])
    ax_top = fig.add_subplot(grid[0, 0])
    middle = grid[0, 1].subgridspec(2, 1, height_ratios=[1.4, 1.0])
    ax_depth = fig.add_subplot(middle[0])
    ax_cost = fig.add_subplot(middle[1], sharex=ax_depth)
    # one column of fields, or with several targets and C^S a row per target (C^W | C^S)
    rows, cols = (n_fields, 1) if n_fields <= 3 else (k, 2)
    right = grid[0, 2].subgridspec(rows, cols)
    fields_axes = [fig.add_subplot(right[i // cols, i % cols]) for i in range(n_fields)]
    if cols == 2:  # row i: target i's C^W then its C^S
        order = [2 * i for i in range(k)] + [2 * i + 1 for i in range(k)]
        fields_axes = [fields_axes[j] for j in order]
    norm = Normalize(*DEFAULT_TL_RANGE_DB)

    _draw_top_view(ax_top, rec, n, ref, lay, labels)
    _draw_depth(ax_depth, rec, n, ref, world, lay, norm, labels)
    _draw_cost(ax_cost, rec, n, ref, lay, labels)
    tl_axes, cs_axes = fields_axes[:k], fields_axes[k:]
    for i, tgt in enumerate(rec.scenario.targets):
        f = world.cw_fields[i]
        title = rf"{tgt.name} $\rightarrow$ carrier: $C^W$, {f.frequency:g} Hz"
        _draw_field(tl_axes[i], f, title, i, rec, n, ref, lay)
        if hide and world.cs_fields is not None:
            g = world.cs_fields[i]
            title = rf"carrier $\rightarrow$ {tgt.name}: $C^S$, {g.frequency:g} Hz"
            _draw_field(cs_axes[i], g, title, i, rec, n, ref, lay)
    bottom_row = fields_axes[-cols:] if cols == 2 else fields_axes[-1:]
    for ax in fields_axes:
        if ax not in bottom_row:
            ax.set_xlabel("")
    cbar = fig.colorbar(
        ScalarMappable(norm=norm, cmap=TL_CMAP), ax=fields_axes, label="TL, cost (dB)"
    )
    return EpisodeFigure(fig, ax_top, ax_depth, ax_cost, tuple(tl_axes), tuple(cs_axes), cbar)


def _white_line(**kwargs: Any) -> dict[str, Any]:
    """Style of the carrier over a colour map: white with a thin black outline."""
    import matplotlib.patheffects as pe

    style: dict[str, Any] = {"color": "white", "linewidth": 1.3}
    style.update(kwargs)
    style["path_effects"] = [
        pe.Stroke(linewidth=float(style["linewidth"]) + 1.2, foreground="black"),
        pe.Normal(),
    ]
    return style


def _draw_top_view(
    ax: Axes,
    rec: EpisodeRecord,
    n: int,
    ref: _Reference | None,
    lay: EpisodeLayout,
    labels: tuple[str, str],
) -> None:
    """Tracks in the horizontal plane: carrier, true targets, TMA estimates and 2-sigma."""
    from matplotlib.lines import Line2D

    c = rec.carrier[:n] / 1e3
    ctrl = rec.controlled[:n]
    handles = [
        Line2D([], [], color=CARRIER_COLOR, marker=".", label=f"carrier ({labels[0]})"),
    ]
    if ref is not None and ref.record is not None:
        rc = ref.record.carrier[:n] / 1e3
        ax.plot(
            rc[:, 0], rc[:, 1], "--", color=REFERENCE_COLOR, linewidth=1.2, gid="reference-track"
        )
        handles.append(
            Line2D([], [], linestyle="--", color=REFERENCE_COLOR, label=f"carrier ({labels[1]})")
        )
    ax.plot(
        c[:, 0], c[:, 1], "-", color=CARRIER_COLOR, linewidth=1.5, zorder=3, gid="carrier-track"
    )
    ax.plot(c[ctrl, 0], c[ctrl, 1], ".", color=CARRIER_COLOR, markersize=4, zorder=3)
    ellipses = ellipse_times(rec, n, lay.ellipse_every)
    if rec.tma_mean is not None and rec.tma_cov is not None:
        est, cov = rec.tma_mean[:n], rec.tma_cov[:n]
        for k in range(rec.n_targets):
            ax.plot(
                est[:, k, 0] / 1e3,
                est[:, k, 2] / 1e3,
                "-",
                color="black",
                linewidth=0.9,
                gid="tma-estimate",
            )
        for i, k in ellipses:
            ring = _ellipse_points(est[i, k, [0, 2]], cov[i, k][np.ix_([0, 2], [0, 2])])
            latest = i == n - 1
            ax.plot(
                ring[:, 0] / 1e3,
                ring[:, 1] / 1e3,
                "-",
                color="black",
                linewidth=1.4 if latest else 0.6,
                zorder=2.5 if latest else 2,
                gid="tma-ellipse",
            )
        every_min = lay.ellipse_every * rec.scenario.time_step / 60.0
        handles.append(Line2D([], [], color="black", linewidth=0.9, label="TMA estimate"))
        handles.append(
            Line2D(
                [],
                [],
                color="black",
                linewidth=0,
                marker="o",
                markerfacecolor="none",
                markersize=7,
                label=f"TMA 2σ, every {every_min:g} min (bold: latest)",
            )
        )
    for k, tgt in enumerate(rec.scenario.targets):
        color = TARGET_COLORS[k % len(TARGET_COLORS)]
        w = rec.targets[:n, k] / 1e3
        ax.plot(w[:, 0], w[:, 2], "-", color=color, linewidth=1.5, zorder=3, gid="target-track")
        ax.plot(w[0, 0], w[0, 2], "s", color=color, markersize=5, zorder=4)
        ax.plot(w[-1, 0], w[-1, 2], "o", color=color, markersize=6, zorder=4)
        ax.annotate(
            tgt.name,
            (w[-1, 0], w[-1, 2]),
            xytext=(-4, 5),
            textcoords="offset points",
            ha="right",
            fontsize="small",
            color=color,
            fontweight="bold",
        )
        handles.append(Line2D([], [], color=color, label=f"{tgt.name} true track"))
    ax.plot(c[0, 0], c[0, 1], "s", color=CARRIER_COLOR, markersize=5, zorder=4)
    ax.plot(
        c[-1, 0],
        c[-1, 1],
        "o",
        color=CARRIER_COLOR,
        markeredgecolor="black",
        markersize=6,
        zorder=4,
    )
    end = "end" if n == rec.n_times else "now"
    handles += [
        Line2D([], [], linewidth=0, marker="s", color="0.45", markersize=5, label="start"),
        Line2D([], [], linewidth=0, marker="o", color="0.45", markersize=6, label=end),
    ]
    t_min = rec.time_s[n - 1] / 60.0
    seed = "" if rec.seed is None else f", seed {rec.seed}"
    ax.set_title(f"{rec.scenario.name}{seed}: t = {t_min:.0f} min", fontsize="medium")
    ax.set_xlabel("x east (km)")
    ax.set_ylabel("y north (km)")
    ax.set_xlim(*lay.xy_km[0])
    ax.set_ylim(*lay.xy_km[1])
    ax.set_aspect("equal", adjustable="box")
    ax.grid(alpha=0.25)
    ax.legend(
        handles=handles,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.12),
        ncol=2,
        fontsize="x-small",
        frameon=False,
        handlelength=1.8,
        columnspacing=1.0,
    )


def _draw_depth(
    ax: Axes,
    rec: EpisodeRecord,
    n: int,
    ref: _Reference | None,
    world: World,
    lay: EpisodeLayout,
    norm: Any,
    labels: tuple[str, str],
) -> None:
    """Carrier depth against time over the stage cost of every depth (see the module notes)."""
    t = rec.time_s / 60.0
    dz = float(world.cw_fields[0].depths[1] - world.cw_fields[0].depths[0])
    depths = np.arange(0.0, lay.max_depth + dz, dz)
    strip = cost_by_depth(rec.head(n), world, depths)
    z = rec.carrier[:n, 2]
    ctrl = rec.controlled[:n]
    if strip is not None:
        ax.pcolormesh(
            _edges(t, rec.scenario.time_step / 60.0)[: n + 1],
            _edges(depths, dz),
            np.clip(strip, *DEFAULT_TL_RANGE_DB),
            cmap=TL_CMAP,
            norm=norm,
            shading="flat",
            rasterized=True,
        )
        ax.plot(t[:n], z, gid="carrier-depth", **_white_line())
        ax.plot(t[:n][ctrl], z[ctrl], "o", markersize=2.5, **_white_line(linewidth=0))
        what = "depth: carrier (white) over the cost at every depth"
    else:  # detect-and-hide without reciprocity: the received cost only
        ax.plot(t[:n], z, "-", color="black", linewidth=0.8, gid="carrier-depth")
        ax.scatter(
            t[:n],
            z,
            c=rec.cost[:n],
            cmap=TL_CMAP,
            norm=norm,
            s=14,
            edgecolors="black",
            linewidths=0.3,
            zorder=3,
        )
        what = "depth: carrier, coloured by its cost"
    if ref is not None and ref.record is not None:
        ax.plot(
            t[:n],
            ref.record.carrier[:n, 2],
            "--",
            color="black",
            linewidth=1.1,
            gid="reference-depth",
        )
        what += f"; dashed: {labels[1]}"
    for limit in (world.limits.min_depth, world.limits.max_depth):
        ax.axhline(limit, color="black", linestyle=":", linewidth=0.8)
    if lay.prefix_end_min is not None:
        ax.axvline(lay.prefix_end_min, color="black", linestyle="-.", linewidth=0.9)
    ax.set_xlim(*lay.time_min)
    ax.set_ylim(lay.max_depth, 0.0)
    ax.set_ylabel("depth (m)")
    ax.set_title(what, fontsize="small")
    ax.tick_params(labelbottom=False)


def _draw_cost(
    ax: Axes,
    rec: EpisodeRecord,
    n: int,
    ref: _Reference | None,
    lay: EpisodeLayout,
    labels: tuple[str, str],
) -> None:
    """Stage cost against time: the episode's, the reference's, C^W per target, the prefix."""
    t = rec.time_s / 60.0
    ctrl = rec.controlled[:n]
    if lay.prefix_end_min is not None:
        ax.axvspan(
            lay.time_min[0],
            lay.prefix_end_min,
            color=PREFIX_COLOR,
            linewidth=0,
            zorder=0,
            label="prefix (not scored)",
        )
    if lay.per_target_cw:
        for k, tgt in enumerate(rec.scenario.targets):
            color = TARGET_COLORS[k % len(TARGET_COLORS)]
            ax.plot(
                t[:n], rec.cw[:n, k], "-", color=color, linewidth=0.9, label=f"$C^W$ {tgt.name}"
            )
    if ref is not None:
        ax.plot(
            t[:n],
            ref.cost[:n],
            "--",
            color=REFERENCE_COLOR,
            linewidth=1.4,
            label=labels[1],
            gid="reference-cost",
        )
    what = labels[0] if lay.per_target_cw else f"{labels[0]} ($C^W$)"
    ax.plot(t[:n], rec.cost[:n], "-", color=CARRIER_COLOR, linewidth=1.5, label=what, gid="cost")
    ax.plot(t[:n][ctrl], rec.cost[:n][ctrl], ".", color=CARRIER_COLOR, markersize=4)
    means = []
    for name, cost, scored in [(labels[0], rec.cost, rec.controlled)] + (
        [] if ref is None else [(labels[1], ref.cost, rec.controlled)]
    ):
        c = cost[:n][scored[:n]]
        c = c[np.isfinite(c)]
        if c.size:
            means.append(f"{name} {c.mean():.1f}")
    title = (
        "received cost; mean: " + ", ".join(means) + " dB"
        if means
        else "received cost (no controlled step yet)"
    )
    ax.set_title(title, fontsize="small")
    ax.set_xlim(*lay.time_min)
    ax.set_ylim(*lay.cost_db)
    ax.set_xlabel("time (min)")
    ax.set_ylabel("cost (dB)")
    ax.grid(alpha=0.25)
    n_entries = len(ax.get_legend_handles_labels()[1])
    ax.legend(
        loc="upper center",
        fontsize="x-small",
        ncol=min(n_entries, 3),
        framealpha=0.9,
        handlelength=1.5,
        columnspacing=0.8,
        borderaxespad=0.3,
    )


def _draw_field(
    ax: Axes,
    field: Any,
    title: str,
    k: int,
    rec: EpisodeRecord,
    n: int,
    ref: _Reference | None,
    lay: EpisodeLayout,
) -> None:
    """One target's field, zoomed to the episode's ranges, with the carrier's (range, depth)."""
    draw_tl_diagram(
        field,
        ax=ax,
        colorbar=False,
        title=title,
        range_window_km=lay.ranges_km[k],
        max_depth=lay.max_depth,
    )
    ax.title.set_fontsize("small")
    r = ranges_m(rec)[:n, k] / 1e3
    z = rec.carrier[:n, 2]
    ctrl = rec.controlled[:n]
    if ref is not None and ref.record is not None:
        rr = ranges_m(ref.record)[:n, k] / 1e3
        ax.plot(
            rr,
            ref.record.carrier[:n, 2],
            "--",
            color="black",
            linewidth=1.1,
            gid="reference-range-depth",
        )
    ax.plot(r, z, gid="carrier-range-depth", **_white_line())
    ax.plot(r[ctrl], z[ctrl], "o", markersize=2.5, **_white_line(linewidth=0))
    ax.plot(r[0], z[0], "s", markersize=5, **_white_line(linewidth=0))
    ax.plot(r[-1], z[-1], "o", markersize=6, **_white_line(linewidth=0))


def figure_to_rgb(fig: Figure) -> np.ndarray:
    """The figure's pixels as a uint8 array of shape (H, W, 3); closes the figure."""
    import matplotlib.pyplot as plt

    fig.canvas.draw()
    # the Agg canvas (matplotlib.use("Agg") above) has buffer_rgba; the base class does not
    rgba = np.asarray(fig.canvas.buffer_rgba())  # type: ignore[attr-defined]
    out = rgba[..., :3].copy()
    plt.close(fig)
    return out


def render_frame(record: EpisodeRecord, world: World | None = None) -> np.ndarray:
    """An episode's latest state as an RGB frame (H, W, 3) uint8 (``render_mode="rgb_array"``)."""
    return figure_to_rgb(draw_episode(record, world).figure)


def save_episode_png(
    record: EpisodeRecord,
    path: str | Path,
    world: World | None = None,
    dpi: int = 100,
    **kwargs: Any,
) -> Path:
    """Draw an episode to a PNG for reports; returns the path.

    Parameters
    ----------
    record : EpisodeRecord
        The episode.
    path : str or Path
        The PNG to write; its folder is created if needed.
    world : World, optional
        The world of the record's scenario (built from it when None).
    dpi : int
        Pixels per inch.
    **kwargs
        Passed to :func:`draw_episode` (``reference``, ``label``, ``figsize``, ...).

    Returns
    -------
    Path
    """
    import matplotlib.pyplot as plt

    fig = draw_episode(record, world, **kwargs).figure
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
