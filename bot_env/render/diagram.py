"""The sound propagation diagram (the paper's Fig. 1): TL against range and depth."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from bot_env.acoustics.field import TLField

if TYPE_CHECKING:  # matplotlib is imported lazily, only when a figure is drawn
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

DEFAULT_TL_RANGE_DB = (40.0, 120.0)  # colour scale; saturated at 120 dB as in the paper


def draw_tl_diagram(
    field: TLField,
    ax: Axes | None = None,
    *,
    tl_range_db: tuple[float, float] = DEFAULT_TL_RANGE_DB,
    title: str | None = None,
    colorbar: bool = True,
    floor_depth: float | None = None,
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

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib

    if ax is None:
        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(8, 4), layout="constrained")
    else:
        fig = ax.get_figure(root=True)  # type: ignore[assignment]
    lo, hi = tl_range_db
    mesh = ax.pcolormesh(
        field.ranges / 1000.0,
        field.depths,
        np.clip(field.values, lo, hi),
        cmap="jet_r",
        vmin=lo,
        vmax=hi,
        shading="nearest",
        rasterized=True,
    )
    ax.plot(
        [0.0],
        [field.source_depth],
        marker="*",
        color="white",
        markersize=14,
        markeredgecolor="black",
        label="source",
    )
    if floor_depth is not None and floor_depth <= field.max_depth:
        ax.axhline(floor_depth, color="saddlebrown", linewidth=2)
    ax.set_xlim(0.0, field.max_range / 1000.0)
    ax.set_ylim(field.max_depth, 0.0)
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
