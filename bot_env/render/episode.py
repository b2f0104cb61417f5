"""Drawing an episode from its record, around the story: which depth, what it heard, at what cost.

Everything is drawn from an :class:`~bot_env.record.EpisodeRecord` and the world's TL fields
(rebuilt from the record's scenario if not given), beside another agent's run of the same
episode (``reference``: e.g. the oracle's record, or just its stage costs) if given.

Panels of :func:`draw_episode`, left to right:

* **top view** (x east, y north, km): the carrier's track (dots: the controlled steps), every
  target's true track, the TMA estimates with their 2-sigma position ellipses along the track
  (every ``ellipse_every`` recorded times; the latest one bold), start (square) and end (circle)
  markers, the reference's track dashed. The legend is under the panel, never over a track.
* **depth vs time**: the carrier's depth (white) over the stage cost every depth would have
  had at the carrier's horizontal position and time (the true targets): under the line the
  cost it received, above and below what the other depths offered (is it in the low-loss
  duct, and how does the duct move with range?). Operating limits dotted, the reference's
  depth dashed, the end of the filtering-only prefix a vertical dash-dot line.
* **cost vs time** (sharing the time axis): the stage cost the carrier received, the
  reference's (dashed), the received C^W of each target when the cost is not simply one
  target's C^W (two targets, or detect and hide); the filtering-only prefix of scenarios 3-4
  shaded (its costs are not scored). The title gives the mean costs over the controlled steps.
* **TL panels**: every target's C^W field with the carrier's (range, depth) track; with the
  detect-and-hide cost (and reciprocity), also each target's C^S field. The range axis is
  zoomed to the episode's carrier-target ranges plus a margin, the depth axis to the
  operating depths.

Two colour bars, one colour map (the paper's: dark red loud, dark blue quiet): the TL fields'
(TL in dB, 40-120 dB as in the paper) and the depth strip's, in stage-cost dB scaled to the
costs the strip shows (a detect-and-hide cost is often below 40 dB). Axis and colour limits
come from the whole record (and the reference), also when only its first ``upto`` times are
drawn: the frames of an animation do not jump (:mod:`bot_env.render.layout`). The drawn agent
is named (``label``) in the legends and the cost panel's title. Two draws of the same episode
are the same pixels (:mod:`bot_env.render.reproducible`). Matplotlib is imported lazily.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from bot_env.record import EpisodeRecord
from bot_env.render.checks import (
    ReferenceRun,
    check_figsize,
    check_record,
    check_reference,
    check_world,
)
from bot_env.render.field_panels import draw_field_panels
from bot_env.render.layout import episode_layout
from bot_env.render.style import DEFAULT_TL_RANGE_DB, TL_CMAP, UNNAMED
from bot_env.render.time_panels import draw_cost_panel, draw_depth_panel
from bot_env.render.top_view import draw_top_view
from bot_env.validation import as_int
from bot_env.world import World

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.colorbar import Colorbar
    from matplotlib.figure import Figure

__all__ = [
    "DEFAULT_FIGSIZE",
    "EpisodeFigure",
    "draw_episode",
    "figure_to_rgb",
    "render_frame",
    "save_episode_png",
    "shown_label",
]

DEFAULT_FIGSIZE = (13.0, 5.4)  # inches: 1040 x 432 px at the report's 80 dpi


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
        The TL scale (dB) of the fields.
    cost_colorbar : matplotlib.colorbar.Colorbar
        The stage-cost scale (dB) of the depth panel's strip, scaled to its costs.
    """

    figure: Figure
    top_view: Axes
    depth_panel: Axes
    cost_panel: Axes
    tl_panels: tuple[Axes, ...]
    cs_panels: tuple[Axes, ...]
    colorbar: Colorbar
    cost_colorbar: Colorbar


def draw_episode(
    record: EpisodeRecord,
    world: World | None = None,
    *,
    upto: int | None = None,
    reference: EpisodeRecord | np.ndarray | None = None,
    label: str | None = None,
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
        when None.
    upto : int, optional
        Number of recorded times to draw, in ``[1, record.n_times]`` (default: all).
    reference : EpisodeRecord or array_like, optional
        Another agent's run of the same episode (e.g. the oracle's): its record (its track,
        depth and cost are drawn dashed) or only its stage costs in dB
        (:func:`~bot_env.render.checks.check_reference`).
    label : str, optional
        The drawn agent's name in the legends and titles (e.g. ``"mdp"``); the carrier is
        called just "carrier" when None. A name holding a file path (``ppo:models/x/0.zip``)
        is shown without its folders (:func:`shown_label`).
    reference_label : str
        The reference's name (e.g. ``"oracle"``).
    ellipse_every : int, optional
        Draw a TMA 2-sigma ellipse every this many recorded times (and at the latest time);
        default: about :data:`~bot_env.render.layout.ELLIPSES_PER_EPISODE` along the record.
    figsize : (float, float)
        Figure size (inches).

    Raises
    ------
    ConfigError
        If an argument is not valid (:mod:`bot_env.render.checks`), or ``upto`` or
        ``ellipse_every`` is out of range.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    from bot_env.render.reproducible import ReproducibleLayout

    rec = check_record(record)
    n = rec.n_times if upto is None else as_int(upto, "upto", ge=1, le=rec.n_times)
    checked = None if reference is None else check_reference(reference, rec)
    ref = ReferenceRun.from_checked(checked)
    world = check_world(world, rec)
    figsize = check_figsize(figsize)
    lay = episode_layout(rec, world, checked, ellipse_every)
    labels = (shown_label(label) or UNNAMED, shown_label(reference_label) or "reference")
    hide = rec.scenario.cost.kind == "detect_and_hide" and world.cs_fields is not None
    k = rec.n_targets

    fig = plt.figure(figsize=figsize, layout=ReproducibleLayout())
    ax_top, ax_depth, ax_cost, fields_axes = _episode_axes(fig, k, k * (2 if hide else 1))
    norm = Normalize(*DEFAULT_TL_RANGE_DB)
    cost_norm = Normalize(*lay.depth_cost_db)
    draw_top_view(ax_top, rec, n, ref, lay, labels)
    draw_depth_panel(ax_depth, rec, n, ref, world, lay, cost_norm, labels)
    draw_cost_panel(ax_cost, rec, n, ref, lay, labels)
    tl_axes, cs_axes = fields_axes[:k], fields_axes[k:]
    draw_field_panels(tl_axes, cs_axes, rec, n, ref, world, lay)
    _range_label_below_only(fields_axes)
    scale = ScalarMappable(norm=norm, cmap=TL_CMAP)
    cbar = fig.colorbar(scale, ax=fields_axes, label="TL (dB)")
    cost_scale = ScalarMappable(norm=cost_norm, cmap=TL_CMAP)
    cost_cbar = fig.colorbar(cost_scale, ax=ax_depth, label="stage cost (dB)", pad=0.02)
    tl_panels, cs_panels = tuple(tl_axes), tuple(cs_axes)
    return EpisodeFigure(fig, ax_top, ax_depth, ax_cost, tl_panels, cs_panels, cbar, cost_cbar)


def shown_label(name: str | None) -> str | None:
    """An agent's name as the figure shows it: without the folders of a path in it.

    ``"ppo:models/ppo/bot_env_Scenario1-v0/0.zip"`` is shown ``"ppo:0.zip"`` (the figure's
    title names the scenario); None stays None, other names are kept.
    """
    if name is None:
        return None
    return re.sub(r"[^\s:()\[\],=]*[/\\]", "", str(name)) or str(name)


def _episode_axes(fig: Figure, k: int, n_fields: int) -> tuple[Axes, Axes, Axes, list[Axes]]:
    """The panels: top view | depth over cost | the ``n_fields`` fields (C^W first, then C^S).

    One column of fields up to three; with more, two columns: with the C^S fields
    (``n_fields == 2 k``) a row per target, its C^W then its C^S, else the C^W fields row by
    row.
    """
    grid = fig.add_gridspec(1, 3, width_ratios=[1.0, 1.2, 1.2])
    ax_top = fig.add_subplot(grid[0, 0])
    middle = grid[0, 1].subgridspec(2, 1, height_ratios=[1.4, 1.0])
    ax_depth = fig.add_subplot(middle[0])
    ax_cost = fig.add_subplot(middle[1], sharex=ax_depth)
    pairs = n_fields == 2 * k and n_fields > 3
    rows, cols = (n_fields, 1) if n_fields <= 3 else (-(-n_fields // 2), 2)
    right = grid[0, 2].subgridspec(rows, cols)
    fields_axes = [fig.add_subplot(right[i // cols, i % cols]) for i in range(n_fields)]
    if pairs:  # row i: target i's C^W then its C^S
        order = [2 * i for i in range(k)] + [2 * i + 1 for i in range(k)]
        fields_axes = [fields_axes[j] for j in order]
    return ax_top, ax_depth, ax_cost, fields_axes


def _range_label_below_only(fields_axes: list[Axes]) -> None:
    """Remove the range label of every field panel that has another panel below it."""
    cells = set()
    for ax in fields_axes:
        spec = ax.get_subplotspec()
        if spec is not None:
            cells.add((spec.rowspan.start, spec.colspan.start))
    for ax in fields_axes:
        spec = ax.get_subplotspec()
        if spec is not None and (spec.rowspan.start + 1, spec.colspan.start) in cells:
            ax.set_xlabel("")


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
        As for :func:`draw_episode`.
    dpi : int
        Pixels per inch.
    **kwargs
        Passed to :func:`draw_episode` (``reference``, ``label``, ``figsize``, ...).
    """
    import matplotlib.pyplot as plt

    fig = draw_episode(record, world, **kwargs).figure
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
