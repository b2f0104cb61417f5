"""The episode figure's top view (see :mod:`bot_env.render.episode`); matplotlib imported lazily."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from bot_env.render.quantities import ellipse_points, ellipse_times
from bot_env.render.style import CARRIER_COLOR, REFERENCE_COLOR, TARGET_COLORS, UNNAMED

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.lines import Line2D

    from bot_env.record import EpisodeRecord
    from bot_env.render.checks import ReferenceRun
    from bot_env.render.layout import EpisodeLayout


def draw_top_view(
    ax: Axes,
    rec: EpisodeRecord,
    n: int,
    ref: ReferenceRun | None,
    lay: EpisodeLayout,
    labels: tuple[str, str],
) -> None:
    """Tracks in the horizontal plane: carrier, true targets, TMA estimates and 2-sigma.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The panel.
    rec : EpisodeRecord
        The episode; its first ``n`` recorded times are drawn.
    n : int
        Number of recorded times drawn.
    ref : ReferenceRun or None
        The compared run (its track is drawn when its record is known).
    lay : EpisodeLayout
        The whole episode's limits.
    labels : (str, str)
        Names of the drawn agent (``style.UNNAMED`` when not given) and of the reference in
        the legends and titles.
    """
    from matplotlib.lines import Line2D

    handles = _draw_carrier_track(ax, rec, n, ref, labels)
    handles += _draw_estimates(ax, rec, n, lay)
    handles += _draw_targets(ax, rec, n)
    c = rec.carrier[:n] / 1e3
    ax.plot(c[0, 0], c[0, 1], "s", color=CARRIER_COLOR, markersize=5, zorder=4)
    x_end, y_end = c[-1, 0], c[-1, 1]
    ax.plot(x_end, y_end, "o", color=CARRIER_COLOR, markeredgecolor="black", markersize=6, zorder=4)
    end = "end" if n == rec.n_times else "now"
    handles += [
        Line2D([], [], linewidth=0, marker="s", color="0.45", markersize=5, label="start"),
        Line2D([], [], linewidth=0, marker="o", color="0.45", markersize=6, label=end),
    ]
    _finish_top_view(ax, rec, n, lay, handles)


def _draw_carrier_track(
    ax: Axes, rec: EpisodeRecord, n: int, ref: ReferenceRun | None, labels: tuple[str, str]
) -> list[Line2D]:
    """The reference's track (dashed) and the carrier's; their legend handles."""
    from matplotlib.lines import Line2D

    c = rec.carrier[:n] / 1e3
    ctrl = rec.controlled[:n]
    name = labels[0] if labels[0] == UNNAMED else f"carrier ({labels[0]})"
    handles = [Line2D([], [], color=CARRIER_COLOR, marker=".", label=name)]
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
    return handles


def _draw_estimates(ax: Axes, rec: EpisodeRecord, n: int, lay: EpisodeLayout) -> list[Line2D]:
    """The TMA estimates and their 2-sigma ellipses (none without TMA); legend handles."""
    from matplotlib.lines import Line2D

    if rec.tma_mean is None or rec.tma_cov is None:
        return []
    ellipses = ellipse_times(rec, n, lay.ellipse_every)
    est, cov = rec.tma_mean[:n], rec.tma_cov[:n]
    for k in range(rec.n_targets):
        x_km, y_km = est[:, k, 0] / 1e3, est[:, k, 2] / 1e3
        ax.plot(x_km, y_km, "-", color="black", linewidth=0.9, gid="tma-estimate")
    for i, k in ellipses:
        ring = ellipse_points(est[i, k, [0, 2]], cov[i, k][np.ix_([0, 2], [0, 2])])
        x_km, y_km = ring[:, 0] / 1e3, ring[:, 1] / 1e3
        width, zorder = (1.4, 2.5) if i == n - 1 else (0.6, 2)  # the latest bold
        ax.plot(x_km, y_km, "-", color="black", linewidth=width, zorder=zorder, gid="tma-ellipse")
    every_min = lay.ellipse_every * rec.scenario.time_step / 60.0
    return [
        Line2D([], [], color="black", linewidth=0.9, label="TMA estimate"),
        Line2D(
            [],
            [],
            color="black",
            linewidth=0,
            marker="o",
            markerfacecolor="none",
            markersize=7,
            label=f"TMA 2σ, every {every_min:g} min (bold: latest)",
        ),
    ]


def _draw_targets(ax: Axes, rec: EpisodeRecord, n: int) -> list[Line2D]:
    """Every target's true track with its start, end and name; legend handles."""
    from matplotlib.lines import Line2D

    handles = []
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
    return handles


def _finish_top_view(
    ax: Axes, rec: EpisodeRecord, n: int, lay: EpisodeLayout, handles: list[Line2D]
) -> None:
    """Title (scenario, seed, time), axes on the whole episode's box, legend under the panel."""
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
