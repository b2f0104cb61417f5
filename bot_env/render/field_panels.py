"""The episode figure's TL panels (see :mod:`bot_env.render.episode`), each a TL diagram.

Each field is drawn by :func:`~bot_env.render.diagram.draw_tl_diagram` without its own colour
bar: the figure has one for all.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from bot_env.render.diagram import draw_tl_diagram
from bot_env.render.quantities import ranges_m
from bot_env.render.style import white_line

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from bot_env.acoustics.field import TLField
    from bot_env.record import EpisodeRecord
    from bot_env.render.checks import ReferenceRun
    from bot_env.render.layout import EpisodeLayout
    from bot_env.world import World


def draw_field_panels(
    tl_axes: Sequence[Axes],
    cs_axes: Sequence[Axes],
    rec: EpisodeRecord,
    n: int,
    ref: ReferenceRun | None,
    world: World,
    lay: EpisodeLayout,
) -> None:
    """Each target's C^W field on ``tl_axes[k]`` and, when ``cs_axes`` has panels, its C^S.

    The other parameters are those of :func:`~bot_env.render.top_view.draw_top_view`, plus
    the ``world`` that holds the fields.
    """
    for i, tgt in enumerate(rec.scenario.targets):
        f = world.cw_fields[i]
        title = rf"{tgt.name} $\rightarrow$ carrier: $C^W$, {f.frequency:g} Hz"
        draw_field_panel(tl_axes[i], f, title, i, rec, n, ref, lay)
        if cs_axes and world.cs_fields is not None:
            g = world.cs_fields[i]
            title = rf"carrier $\rightarrow$ {tgt.name}: $C^S$, {g.frequency:g} Hz"
            draw_field_panel(cs_axes[i], g, title, i, rec, n, ref, lay)


def draw_field_panel(
    ax: Axes,
    field: TLField,
    title: str,
    k: int,
    rec: EpisodeRecord,
    n: int,
    ref: ReferenceRun | None,
    lay: EpisodeLayout,
) -> None:
    """One target's field, zoomed to the episode's ranges, with the carrier's (range, depth).

    ``field`` is target ``k``'s C^W or C^S field, ``title`` the panel's title; the other
    parameters are those of :func:`~bot_env.render.top_view.draw_top_view`.
    """
    window, max_depth = lay.ranges_km[k], lay.max_depth
    draw_tl_diagram(
        field, ax, colorbar=False, title=title, range_window_km=window, max_depth=max_depth
    )
    ax.title.set_fontsize("small")
    r = ranges_m(rec)[:n, k] / 1e3
    z = rec.carrier[:n, 2]
    ctrl = rec.controlled[:n]
    if ref is not None and ref.record is not None:
        rr, ref_depth = ranges_m(ref.record)[:n, k] / 1e3, ref.record.carrier[:n, 2]
        ax.plot(rr, ref_depth, "--", color="black", linewidth=1.1, gid="reference-range-depth")
    ax.plot(r, z, gid="carrier-range-depth", **white_line())
    ax.plot(r[ctrl], z[ctrl], "o", markersize=2.5, **white_line(linewidth=0))
    ax.plot(r[0], z[0], "s", markersize=5, **white_line(linewidth=0))
    ax.plot(r[-1], z[-1], "o", markersize=6, **white_line(linewidth=0))
