"""``bot field``: compute (or load) a PyRAM TL field and draw its propagation diagram."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from agents.cli.common import SubParsers


def add_parser(sub: SubParsers) -> None:
    """Register ``bot field``."""
    p = sub.add_parser(
        "field",
        help="compute a TL field with PyRAM and draw its propagation diagram",
        description="Compute (or load from the cache) the transmission-loss field of a point "
        "source and draw it against range and depth, saturated at 120 dB (the paper's Fig. 1).",
    )
    p.add_argument("--ocean", default="temperate", help="shipped ocean name or YAML path")
    p.add_argument("--source-depth", type=float, default=100.0, help="source depth (m)")
    p.add_argument("--frequency", type=float, default=300.0, help="frequency (Hz)")
    p.add_argument(
        "--max-range",
        type=float,
        default=None,
        help="last range (m); default: about two cycles of the ocean's sound channel (its "
        "convergence zones: 140 km for munk, 90 km for temperate), 40 km without one",
    )
    p.add_argument(
        "--max-depth",
        type=float,
        default=None,
        help="deepest receiver (m); default: the ocean's floor",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("diagram.png"),
        help="figure to write, PNG or another format matplotlib writes (.pdf, .svg, ...)",
    )
    p.add_argument("--no-cache", action="store_true", help="do not read or write the disk cache")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Compute the field, print its summary and write the diagram."""
    from matplotlib.backend_bases import FigureCanvasBase

    from agents.experiments.outputs import check_out_file
    from bot_env.acoustics.loss_model import TransmissionLossModel
    from bot_env.acoustics.settings import FieldGrid
    from bot_env.render.diagram import draw_tl_diagram

    # before the field is computed (minutes with PyRAM): a format matplotlib writes, a folder
    # that can be written
    formats = FigureCanvasBase.get_supported_filetypes()
    check_out_file(args.out, [f".{f}" for f in formats], "out")

    max_range, max_depth, window = field_window(args.ocean, args.max_range, args.max_depth)
    if window:
        print(f"window: {window}")
    grid = FieldGrid(max_range=max_range, max_depth=max_depth)
    model = TransmissionLossModel(
        args.ocean, args.frequency, grid=grid, cache=False if args.no_cache else None
    )
    t0 = time.perf_counter()
    field = model.field(args.source_depth)
    elapsed = time.perf_counter() - t0
    how = "computed" if model.cache is None or model.cache.misses else "loaded from cache"
    print(
        f"field {how} in {elapsed:.2f} s: ocean {model.ocean.name}, {field.frequency:g} Hz, "
        f"source {field.source_depth:g} m, {field.values.shape[1]} ranges x "
        f"{field.values.shape[0]} depths, TL {field.values.min():.1f}-{field.values.max():.1f} dB"
    )
    fig = draw_tl_diagram(field, floor_depth=model.ocean.min_depth)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")
    return 0


def field_window(
    ocean: str, max_range: float | None, max_depth: float | None
) -> tuple[float, float, str]:
    """The field's last range and deepest receiver (m): the flags, else the ocean's window.

    Parameters
    ----------
    ocean : str
        Shipped ocean name or YAML path.
    max_range, max_depth : float or None
        ``--max-range`` and ``--max-depth`` (m); None: from
        :func:`bot_env.render.diagram_window.default_window` (two ray cycles of the ocean's
        sound channel, its whole depth).

    Returns
    -------
    (float, float, str)
        The range and depth (m), and what the defaults chose ("" when both flags are given).
    """
    from bot_env.ocean import load_ocean
    from bot_env.render.diagram_window import default_window

    if max_range is not None and max_depth is not None:
        return float(max_range), float(max_depth), ""
    window = default_window(load_ocean(ocean))
    chosen = [window.range_reason()] if max_range is None else []
    chosen += [window.depth_reason()] if max_depth is None else []
    r = window.max_range if max_range is None else float(max_range)
    z = window.max_depth if max_depth is None else float(max_depth)
    return r, z, ", ".join(chosen)
