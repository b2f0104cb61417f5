"""An episode's figure (PNG) and animation (GIF) for a report, drawn from its record.

:func:`episode_media` is a job for :func:`agents.experiments.parallel.run_jobs` that returns
the files as bytes for the caller to write, so it can run on any node of a cluster.
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path
from typing import Any

from agents.registry import ORACLE_AGENT
from bot_env.record import EpisodeRecord

REPORT_FIGURE_DPI = 80  # the 13 x 5.4 in figure at 1040 x 432 px: its smallest text ~8 px


def media_stem(env_id: str, label: str, seed: int) -> str:
    """File stem of an episode's media: ``episode_<Scenario>_<agent>_seed<seed>``."""
    safe = re.sub(r"[^A-Za-z0-9_.\[\]-]+", "_", label)
    return f"episode_{env_id.split('/')[-1]}_{safe}_seed{seed}"


def episode_media(
    record: EpisodeRecord,
    stem: str,
    animate: bool,
    fps: float,
    every: int = 1,
    colors: int | None = None,
    label: str | None = None,
    reference: EpisodeRecord | None = None,
    reference_label: str = ORACLE_AGENT,
) -> dict[str, Any]:
    """Draw a recorded episode (PNG) and, if ``animate``, animate it (GIF).

    Parameters
    ----------
    record : EpisodeRecord
    stem : str
        File stem (:func:`media_stem`).
    animate : bool
        Also write the GIF.
    fps, every, colors
        GIF frames per second, drawn time stride and palette size (None: ``DEFAULT_COLORS``
        of :mod:`bot_env.render.animation`).
    label : str, optional
        The drawn agent's name in the figure's legends and titles (the comparison's media
        agent; None: just "carrier").
    reference : EpisodeRecord, optional
        Another agent's record of the same episode (the oracle's), drawn dashed beside it.
    reference_label : str
        Its name in the legends.

    Returns
    -------
    dict
        ``files`` (name -> bytes), ``stem`` and ``mean_cost`` (dB, over the controlled steps).
    """
    from bot_env.render.episode import save_episode_png
    from bot_env.world import World

    world = World(record.scenario)
    names: dict[str, Any] = {"reference": reference, "reference_label": reference_label}
    if label is not None:
        names["label"] = label
    with tempfile.TemporaryDirectory() as tmp:
        png = save_episode_png(
            record, Path(tmp) / f"{stem}.png", world, dpi=REPORT_FIGURE_DPI, **names
        )
        files = {png.name: png.read_bytes()}
        if animate:
            from bot_env.render.animation import DEFAULT_COLORS, episode_frames, save_gif

            frames = episode_frames(record, world, every=every, **names)
            colors = DEFAULT_COLORS if colors is None else colors
            gif = Path(save_gif(frames, Path(tmp) / f"{stem}.gif", fps=fps, colors=colors))
            files[gif.name] = gif.read_bytes()
    return {"files": files, "stem": stem, "mean_cost": float(record.controlled_costs().mean())}
