"""A constrained layout whose Axes positions are the same in every draw of the same figure.

Matplotlib's constrained layout solves for the Axes positions with kiwisolver, whose results
differ in their last bits from one solve to the next (its variables are ordered by their
memory addresses, so the sums are taken in another order): 4e-16 of the figure's width, which
is enough to move the anti-aliased edges of a diagonal line by one colour unit here and there
(about twenty pixels of the episode figure's depth line). :class:`ReproducibleLayout` rounds
every position to ``POSITION_DECIMALS`` decimals of the figure (a thousandth of a pixel), so
two renders of the same figure are the same pixels and the same PNG bytes. Imports matplotlib:
import this module lazily.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.layout_engine import ConstrainedLayoutEngine
from matplotlib.transforms import Bbox

POSITION_DECIMALS = 6  # figure fraction: 1e-6 of a 1300 px wide figure is 0.0013 px


class ReproducibleLayout(ConstrainedLayoutEngine):
    """:class:`matplotlib.layout_engine.ConstrainedLayoutEngine`, positions rounded.

    Every Axes' (and colour bar's) original and active positions are rounded to
    ``POSITION_DECIMALS`` decimals of the figure after the layout is solved.
    """

    def execute(self, fig: Figure) -> Any:
        """Solve the layout (:meth:`ConstrainedLayoutEngine.execute`), then round it."""
        out = super().execute(fig)
        for ax in fig.axes:
            in_layout = ax.get_in_layout()  # set_position takes an Axes out of the layout
            for original in (True, False):
                box = ax.get_position(original=original)
                rounded = Bbox(np.round(box.get_points(), POSITION_DECIMALS))
                ax.set_position(rounded, which="original" if original else "active")
            ax.set_in_layout(in_layout)
        return out
