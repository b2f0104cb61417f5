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
    p.add_argument("--max-range", type=float, default=40_000.0, help="last range (m)")
    p.add_argument("--max-depth", type=float, default=1_000.0, help="deepest receiver (m)")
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

    grid = FieldGrid(max_range=args.max_range, max_depth=args.max_depth)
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
