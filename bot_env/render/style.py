"""The colours of the drawings (matplotlib colour specifications), in one place.

The episode figure's panels draw with these colours and :mod:`bot_env.render.animation` keeps
each of them (and samples of the TL colour map) in a GIF's palette.
"""

from __future__ import annotations

from typing import Any

TL_CMAP = "jet_r"  # TL and cost in dB: low loss dark red, high loss dark blue, as in the paper
DEFAULT_TL_RANGE_DB = (40.0, 120.0)  # its scale; saturated at 120 dB as in the paper

#: the carrier's name in the legends when the drawn agent's is not given
UNNAMED = "carrier"

CARRIER_COLOR = "tab:blue"
TARGET_COLORS = ("tab:green", "tab:purple", "tab:brown", "tab:pink")  # target k: [k % 4]
REFERENCE_COLOR = "tab:gray"  # the reference agent's (e.g. the oracle's) track and cost
PREFIX_COLOR = "0.88"  # the shaded filtering-only prefix
LEGEND_EDGE_COLOR = "0.8"  # matplotlib's legend frame

#: the thin lines' colours: the GIF palette also keeps each one's half tint towards white
#: (the anti-aliased edge of a line over a white background)
LINE_COLORS = (CARRIER_COLOR, *TARGET_COLORS, REFERENCE_COLOR)
#: every flat colour of the episode figure; the GIF palette gives each its own entry
FIGURE_COLORS = (
    "white",
    "black",
    CARRIER_COLOR,
    *TARGET_COLORS,
    REFERENCE_COLOR,
    PREFIX_COLOR,
    LEGEND_EDGE_COLOR,
)


def white_line(**kwargs: Any) -> dict[str, Any]:
    """``Axes.plot`` keywords of the carrier over a colour map: white, outlined in black.

    Parameters
    ----------
    **kwargs
        Line properties that override the defaults (``linewidth`` 1.3); the outline is 1.2
        points wider than the line.
    """
    import matplotlib.patheffects as pe

    style: dict[str, Any] = {"color": "white", "linewidth": 1.3}
    style.update(kwargs)
    style["path_effects"] = [
        pe.Stroke(linewidth=float(style["linewidth"]) + 1.2, foreground="black"),
        pe.Normal(),
    ]
    return style
