"""The default window of a propagation diagram (``bot field``): what shows an ocean's structure.

Depth: the whole water column, down to the deepest floor. Range: :data:`WINDOW_CYCLES` cycles
of the ocean's sound channel, the horizontal distance in which its steepest refracted ray
(the one that just grazes the surface, or the floor, whichever is slower) goes down and comes
back up (:func:`ray_cycle_m`): in deep water the spacing of the convergence zones (about 62 km
for Munk's profile), in a temperate ocean whose floor is below the depth where the speed
regains its near-surface value, the same. Without such a ray (the speed falls all the way to
the floor, or is constant) the window is :data:`FALLBACK_RANGE_M`.

Ray theory on the piecewise-linear profile: in a layer of gradient ``g`` a ray of Snell
parameter ``p = 1 / c_v`` (``c_v`` the speed where it is horizontal) goes
``(sqrt(1 - p^2 c_1^2) - sqrt(1 - p^2 c_2^2)) / (p g)`` in range, exactly (a circle's arc).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bot_env.ocean import Ocean

__all__ = ["DiagramWindow", "default_window", "ray_cycle_m"]

WINDOW_CYCLES = 2.1  # two whole cycles and a margin for the second zone's width
FALLBACK_RANGE_M = 40_000.0  # without a refracted cycle
RANGE_ROUND_M = 10_000.0  # the default range is rounded up to this (m)
MAX_WINDOW_RANGE_M = 200_000.0  # and at most this (m): a default run stays short
MAX_WINDOW_DEPTH_M = 11_000.0  # the deepest a field's grid goes (FieldGrid)


@dataclass(frozen=True)
class DiagramWindow:
    """A diagram's default extent and why.

    Attributes
    ----------
    max_range : float
        Last range (m).
    max_depth : float
        Deepest receiver (m): the ocean's deepest floor.
    cycle : float or None
        The sound channel's ray cycle (m, :func:`ray_cycle_m`), None without one.
    """

    max_range: float
    max_depth: float
    cycle: float | None

    def range_reason(self) -> str:
        """The default range and why, e.g. ``"140 km (2.2 ray cycles of 62.3 km)"``."""
        if self.cycle is None:
            why = "no refracted ray cycle in this profile"
        else:
            why = f"{WINDOW_CYCLES:g} ray cycles of {self.cycle / 1e3:.1f} km"
        return f"{self.max_range / 1e3:g} km ({why})"

    def depth_reason(self) -> str:
        """The default depth and why, e.g. ``"5000 m (the floor)"``."""
        return f"{self.max_depth:g} m (the floor)"


def ray_cycle_m(depths: np.ndarray, speeds: np.ndarray, floor: float) -> float | None:
    """The range (m) of one cycle of the steepest ray refracted at both of its turns.

    Parameters
    ----------
    depths, speeds : np.ndarray, shape (K,)
        The sound speed profile (m, m/s): increasing depths from 0, speed linear in between.
    floor : float
        Depth of the sea floor (m); the profile is cut there.

    Returns
    -------
    float or None
        Twice the range of the ray that is horizontal where the speed is ``c_v``, the lower
        of the highest speed above the channel's axis (the slowest depth) and the highest
        below it, from that depth to its other turn. None when the axis is at the surface
        or the floor (no channel: the speed only rises or only falls).
    """
    z = np.asarray(depths, dtype=float)
    c = np.asarray(speeds, dtype=float)
    inside = z < floor
    z = np.append(z[inside], floor)
    c = np.append(c[inside], np.interp(floor, depths, speeds))
    axis = int(np.argmin(c))
    c_v = min(float(c[: axis + 1].max()), float(c[axis:].max()))
    if c_v <= c[axis]:
        return None
    # the layers the ray crosses: those around the axis where the speed is below c_v
    top = axis
    while top > 0 and c[top - 1] < c_v:
        top -= 1
    bottom = axis
    while bottom < len(c) - 1 and c[bottom + 1] < c_v:
        bottom += 1
    lo, hi = max(top - 1, 0), min(bottom + 1, len(c) - 1)
    p = 1.0 / c_v
    total = 0.0
    for i in range(lo, hi):
        c1, c2 = min(float(c[i]), c_v), min(float(c[i + 1]), c_v)
        dz = float(z[i + 1] - z[i])
        if dz <= 0.0 or (c1 >= c_v and c2 >= c_v):
            continue
        s1, s2 = math.sqrt(max(1.0 - (p * c1) ** 2, 0.0)), math.sqrt(max(1.0 - (p * c2) ** 2, 0.0))
        g = (float(c[i + 1]) - float(c[i])) / dz
        if g == 0.0:  # isovelocity: a straight ray
            total += dz * p * c1 / s1
        else:  # the part of the layer below c_v (the turn inside the layer)
            total += abs(s1 - s2) / (p * abs(g))
    return 2.0 * total


def default_window(ocean: Ocean) -> DiagramWindow:
    """The diagram window of ``ocean``: its whole depth, :data:`WINDOW_CYCLES` ray cycles.

    The range is rounded up to :data:`RANGE_ROUND_M` and kept within
    :data:`MAX_WINDOW_RANGE_M`; the ray is traced over the water column at the source (range
    0), the depth is the deepest floor anywhere.
    """
    ssp = ocean.sound_speed
    cycle = ray_cycle_m(ssp.depths, ssp.speeds, float(ocean.water_depth(0.0)))
    if cycle is None or cycle <= 0.0:
        max_range, cycle = FALLBACK_RANGE_M, None
    else:
        max_range = RANGE_ROUND_M * math.ceil(WINDOW_CYCLES * cycle / RANGE_ROUND_M)
        max_range = min(max(max_range, RANGE_ROUND_M), MAX_WINDOW_RANGE_M)
    return DiagramWindow(float(max_range), min(ocean.max_depth, MAX_WINDOW_DEPTH_M), cycle)
