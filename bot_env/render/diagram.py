"""The sound propagation diagram (the paper's Fig. 1): TL against range and depth."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from bot_env.acoustics.field import TLField
from bot_env.render.style import DEFAULT_TL_RANGE_DB, TL_CMAP
from bot_env.validation import as_float, fail

if TYPE_CHECKING:  # matplotlib is imported lazily, only when a figure is drawn
    from matplotlib.axes import Axes
    from matplotlib.collections import QuadMesh
    from matplotlib.figure import Figure

__all__ = ["check_window", "draw_tl_diagram"]


def draw_tl_diagram(
    field: TLField,
    ax: Axes | None = None,
    *,
    tl_range_db: tuple[float, float] = DEFAULT_TL_RANGE_DB,
    title: str | None = None,
    colorbar: bool = True,
    floor_depth: float | None = None,
    range_window_km: tuple[float, float] | None = None,
    max_depth: float | None = None,
) -> Figure:
    """Draw TL (dB) against range (km) and receiver depth (m), depth increasing downward.

    Low loss is dark red and high loss dark blue, as in the paper; the scale saturates at
    ``tl_range_db[1]`` (120 dB by default). The source is marked by a white star.

    Parameters
    ----------
    field : TLField
        The field to draw.
    ax : matplotlib Axes, optional
        Where to draw; a new figure is made if omitted.
    tl_range_db : (float, float)
        Colour scale limits in dB.
    title : str, optional
        Axes title; a description of the field by default.
    colorbar : bool
        Add a colour bar labelled in dB.
    floor_depth : float, optional
        Draw the sea floor at this depth (m) if it is inside the plotted depths.
    range_window_km : (float, float), optional
        Draw only these ranges (km; default: the whole field). The field is cropped before it
        is drawn, so a zoomed diagram also draws faster.
    max_depth : float, optional
        Draw depths down to this one (m; default: the deepest of the field).

    Raises
    ------
    ConfigError
        If ``range_window_km`` is not ``(r0, r1)`` with ``0 <= r0 < r1`` inside the field's
        ranges, or ``max_depth`` is not a positive depth.
    """
    fig, ax = _figure_and_axes(ax)
    lo, hi = tl_range_db
    r0, r1, z1 = check_window(field, range_window_km, max_depth)
    mesh = _draw_cells(ax, field, (lo, hi), (r0, r1), z1)
    ax.plot(
        [0.0],
        [field.source_depth],
        marker="*",
        color="white",
        markersize=14,
        markeredgecolor="black",
        label="source",
    )
    if floor_depth is not None and floor_depth <= z1:
        ax.axhline(floor_depth, color="saddlebrown", linewidth=2)
    ax.set_xlim(r0, r1)
    ax.set_ylim(z1, 0.0)
    ax.set_xlabel("range (km)")
    ax.set_ylabel("depth (m)")
    if title is None:
        ocean = field.metadata.get("ocean", "?")
        title = f"TL, ocean {ocean}, {field.frequency:g} Hz, source at {field.source_depth:g} m"
    ax.set_title(title)
    if colorbar:
        cb = fig.colorbar(mesh, ax=ax)
        cb.set_label("TL (dB)")
    return fig


def _figure_and_axes(ax: Axes | None) -> tuple[Figure, Axes]:
    """The figure of ``ax``, or a new figure (8 x 4 inches, Agg) and its axes when None."""
    import matplotlib

    if ax is None:
        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        from bot_env.render.reproducible import ReproducibleLayout

        return plt.subplots(figsize=(8, 4), layout=ReproducibleLayout())
    return ax.get_figure(root=True), ax  # type: ignore[return-value]


def _draw_cells(
    ax: Axes,
    field: TLField,
    tl_range_db: tuple[float, float],
    range_window_km: tuple[float, float],
    max_depth: float,
) -> QuadMesh:
    """The field's cells in the window (and one more on each side: no blank edge), clipped."""
    lo, hi = tl_range_db
    r0, r1 = range_window_km
    dr, dz = field.ranges[1] - field.ranges[0], field.depths[1] - field.depths[0]
    ir = np.flatnonzero((field.ranges >= 1000.0 * r0 - dr) & (field.ranges <= 1000.0 * r1 + dr))
    iz = np.flatnonzero(field.depths <= max_depth + dz)
    return ax.pcolormesh(
        field.ranges[ir] / 1000.0,
        field.depths[iz],
        np.clip(field.values[np.ix_(iz, ir)], lo, hi),
        cmap=TL_CMAP,
        vmin=lo,
        vmax=hi,
        shading="nearest",
        rasterized=True,
    )


def check_window(
    field: TLField, range_window_km: object = None, max_depth: object = None
) -> tuple[float, float, float]:
    """The drawn part of ``field``: ``(r0, r1)`` in km and the deepest depth in m.

    Parameters
    ----------
    field : TLField
        The field.
    range_window_km : (float, float), optional
        Ranges (km) to draw, ``0 <= r0 < r1 <= field.max_range / 1000``; default: all.
    max_depth : float, optional
        Deepest depth (m) to draw, > 0; clipped to the field's deepest. Default: all.

    Raises
    ------
    ConfigError
        For a window that is not two increasing ranges inside the field, or a depth <= 0.
    """
    r_end = field.max_range / 1000.0
    if range_window_km is None:
        r0, r1 = 0.0, r_end
    else:
        allowed = f"(r0, r1) in km with 0 <= r0 < r1 <= {r_end:g} (the field's last range)"
        if not isinstance(range_window_km, (tuple, list, np.ndarray)) or len(range_window_km) != 2:
            raise fail("range_window_km", range_window_km, allowed)
        try:
            r0, r1 = (float(v) for v in range_window_km)
        except (TypeError, ValueError):
            raise fail("range_window_km", range_window_km, allowed) from None
        if not (0.0 <= r0 < r1 <= r_end * (1 + 1e-9)):
            raise fail("range_window_km", (r0, r1), allowed)
    if max_depth is None:
        z1 = field.max_depth
    else:
        z1 = min(as_float(max_depth, "max_depth", gt=0.0, unit="m"), field.max_depth)
    return r0, r1, z1
