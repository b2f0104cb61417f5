"""The propagation diagram's default window (``bot field``): the whole depth, two ray cycles."""

from __future__ import annotations

import argparse
import math

import numpy as np
import pytest

from bot_env.ocean import load_ocean
from bot_env.render.diagram_window import (
    FALLBACK_RANGE_M,
    WINDOW_CYCLES,
    default_window,
    ray_cycle_m,
)


def test_a_linear_channel_cycle_is_the_circle_arcs():
    """Two linear layers meeting at the axis: each half-cycle is an arc of radius c_v / g."""
    g1, g2, c0, axis = 0.05, 0.02, 1480.0, 1000.0
    depths = np.array([0.0, axis, 5000.0])
    speeds = np.array([c0 + g1 * axis, c0, c0 + g2 * 4000.0])  # surface 1530, floor 1560
    c_v = speeds[0]  # the slower of the two maxima: the surface
    # an arc of radius R = c_v / g from the vertex (horizontal) to the axis spans
    # sqrt(R^2 - (c0 / g)^2) in range (the circle's centre is where c would be 0)
    arc = sum(math.sqrt((c_v / g) ** 2 - (c0 / g) ** 2) for g in (g1, g2))
    assert ray_cycle_m(depths, speeds, 5000.0) == pytest.approx(2.0 * arc, rel=1e-6)


def test_no_channel_no_cycle():
    depths = np.array([0.0, 2000.0])
    assert ray_cycle_m(depths, np.array([1520.0, 1480.0]), 2000.0) is None  # falls to the floor
    assert ray_cycle_m(depths, np.array([1500.0, 1500.0]), 2000.0) is None  # isovelocity
    assert ray_cycle_m(depths, np.array([1480.0, 1520.0]), 2000.0) is None  # rises from 0


def test_munks_convergence_zones_and_the_default_window():
    """Munk's profile: convergence zones about every 60 km (Jensen et al. 2011, ch. 1)."""
    munk = load_ocean("munk")
    w = default_window(munk)
    assert w.cycle is not None and 55e3 < w.cycle < 70e3
    assert w.max_range >= 2.0 * w.cycle and w.max_range >= WINDOW_CYCLES * w.cycle
    assert w.max_range % 10_000.0 == 0.0 and w.max_depth == munk.max_depth == 5000.0
    assert "ray cycles" in w.range_reason() and "floor" in w.depth_reason()


def test_temperate_window():
    temperate = load_ocean("temperate")
    w = default_window(temperate)
    assert w.max_depth == temperate.max_depth == 2000.0
    assert w.cycle is not None and w.max_range >= 2.0 * w.cycle > 40e3


def test_fallback_without_a_channel(tmp_path):
    from bot_env.ocean.ocean import Ocean

    temperate = load_ocean("temperate")
    falling = Ocean.from_dict(
        {
            "name": "falling",
            "water_depth": 1000.0,
            "sound_speed": {"kind": "table", "depths": [0.0, 1000.0], "speeds": [1520.0, 1480.0]},
            "seabed": {
                "sound_speed": temperate.seabed.sound_speed,
                "density": temperate.seabed.density,
                "attenuation": temperate.seabed.attenuation,
            },
        }
    )
    w = default_window(falling)
    assert (w.max_range, w.max_depth, w.cycle) == (FALLBACK_RANGE_M, 1000.0, None)


def _field_args(argv):
    from agents.cli.field import add_parser

    parser = argparse.ArgumentParser(prog="bot")
    add_parser(parser.add_subparsers(dest="command"))
    return parser.parse_args(["field", *argv])


def test_bot_field_defaults_to_the_oceans_window_and_flags_win():
    from agents.cli.field import field_window

    args = _field_args(["--ocean", "munk"])
    assert args.max_range is None and args.max_depth is None
    r, z, why = field_window(args.ocean, args.max_range, args.max_depth)
    w = default_window(load_ocean("munk"))
    assert (r, z) == (w.max_range, 5000.0) and r >= 100e3
    assert "ray cycles" in why and "floor" in why
    args = _field_args(["--ocean", "munk", "--max-range", "30000", "--max-depth", "800"])
    assert field_window(args.ocean, args.max_range, args.max_depth) == (30000.0, 800.0, "")
    r, z, why = field_window("munk", None, 800.0)
    assert (r, z) == (w.max_range, 800.0) and "floor" not in why
    r, z, why = field_window("temperate", 25000.0, None)
    assert (r, z) == (25000.0, 2000.0) and "ray cycles" not in why
