"""The episode figure's depth and cost panels against time (see :mod:`bot_env.render.episode`)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from bot_env.render.layout import strip_depths
from bot_env.render.quantities import cell_edges, cost_by_depth
from bot_env.render.style import (
    CARRIER_COLOR,
    PREFIX_COLOR,
    REFERENCE_COLOR,
    TARGET_COLORS,
    TL_CMAP,
    white_line,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from bot_env.record import EpisodeRecord
    from bot_env.render.checks import ReferenceRun
    from bot_env.render.layout import EpisodeLayout
    from bot_env.world import World


def draw_depth_panel(
    ax: Axes,
    rec: EpisodeRecord,
    n: int,
    ref: ReferenceRun | None,
    world: World,
    lay: EpisodeLayout,
    norm: Any,
    labels: tuple[str, str],
) -> None:
    """Carrier depth against time over the stage cost of every depth (see ``render.episode``).

    ``norm`` is the strip's colour scale (a ``matplotlib.colors.Normalize`` of stage cost in
    dB, ``lay.depth_cost_db``: its own colour bar, not the fields'); the other parameters are
    those of :func:`~bot_env.render.top_view.draw_top_view`, plus the ``world`` whose fields
    give the cost at every depth.
    """
    t = rec.time_s / 60.0
    what = _draw_depth_over_cost(ax, rec, n, world, lay, norm)
    if ref is not None and ref.record is not None:
        ref_depth = ref.record.carrier[:n, 2]
        ax.plot(t[:n], ref_depth, "--", color="black", linewidth=1.1, gid="reference-depth")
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


def _draw_depth_over_cost(
    ax: Axes, rec: EpisodeRecord, n: int, world: World, lay: EpisodeLayout, norm: Any
) -> str:
    """The carrier's depth over the cost of every depth (else coloured by its cost); the title."""
    t = rec.time_s / 60.0
    dz = world.cw_fields[0].depth_step
    depths = strip_depths(world, lay.max_depth)
    strip = cost_by_depth(rec.head(n), world, depths)
    z = rec.carrier[:n, 2]
    ctrl = rec.controlled[:n]
    if strip is None:  # detect-and-hide without reciprocity: the received cost only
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
        return "depth: carrier, coloured by its cost"
    ax.pcolormesh(
        cell_edges(t, rec.scenario.time_step / 60.0)[: n + 1],
        cell_edges(depths, dz),
        np.clip(strip, *lay.depth_cost_db),
        cmap=TL_CMAP,
        norm=norm,
        shading="flat",
        rasterized=True,
    )
    ax.plot(t[:n], z, gid="carrier-depth", **white_line())
    ax.plot(t[:n][ctrl], z[ctrl], "o", markersize=2.5, **white_line(linewidth=0))
    return "depth: carrier (white) over the cost at every depth"


def draw_cost_panel(
    ax: Axes,
    rec: EpisodeRecord,
    n: int,
    ref: ReferenceRun | None,
    lay: EpisodeLayout,
    labels: tuple[str, str],
) -> None:
    """Stage cost against time: the episode's, the reference's, C^W per target, the prefix.

    The parameters are those of :func:`~bot_env.render.top_view.draw_top_view`.
    """
    t = rec.time_s / 60.0
    ctrl = rec.controlled[:n]
    if lay.prefix_end_min is not None:
        prefix = (lay.time_min[0], lay.prefix_end_min)
        ax.axvspan(*prefix, color=PREFIX_COLOR, linewidth=0, zorder=0, label="prefix (not scored)")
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
    _finish_cost_panel(ax, lay, _cost_title(rec, n, ref, labels))


def _cost_title(
    rec: EpisodeRecord, n: int, ref: ReferenceRun | None, labels: tuple[str, str]
) -> str:
    """The cost panel's title: the mean costs over the controlled steps drawn so far."""
    means = []
    for name, cost in [(labels[0], rec.cost)] + ([] if ref is None else [(labels[1], ref.cost)]):
        c = cost[:n][rec.controlled[:n]]
        c = c[np.isfinite(c)]
        if c.size:
            means.append(f"{name} {c.mean():.1f}")
    if not means:
        return "received cost (no controlled step yet)"
    return "received cost; mean: " + ", ".join(means) + " dB"


def _finish_cost_panel(ax: Axes, lay: EpisodeLayout, title: str) -> None:
    """Title, the whole episode's limits, labels, grid and the legend in the head room."""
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
