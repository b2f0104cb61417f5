"""An episode's figure (PNG) and animation (GIF) for a report, drawn from its record.

:func:`episode_media` is a job for :func:`agents.experiments.parallel.run_jobs`: it takes an
:class:`~bot_env.record.EpisodeRecord` (returned by the evaluation that ran the episode, so no
episode is run twice) and returns the files as bytes, written by the caller, so the job can
run on any node of a cluster.
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path
from typing import Any

from bot_env.record import EpisodeRecord

REPORT_FIGURE_DPI = 70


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
    colors: int = 32,
) -> dict[str, Any]:
    """Draw a recorded episode (PNG) and, if ``animate``, animate it (GIF).

    Parameters
    ----------
    record : EpisodeRecord
        The episode.
    stem : str
        File stem (:func:`media_stem`).
    animate : bool
        Also write the GIF.
    fps, every, colors
        GIF frames per second, drawn time stride and palette size
        (:func:`bot_env.render.animation.save_gif`).

    Returns
    -------
    dict
        ``files`` (name -> bytes), ``stem`` and ``mean_cost`` (dB, the episode's mean stage
        cost over its controlled steps).
    """
    from bot_env.render.episode import save_episode_png
    from bot_env.world import World

    world = World(record.scenario)
    files: dict[str, bytes] = {}
    with tempfile.TemporaryDirectory() as tmp:
        png = save_episode_png(record, Path(tmp) / f"{stem}.png", world, dpi=REPORT_FIGURE_DPI)
        files[png.name] = png.read_bytes()
        if animate:
            from bot_env.render.animation import episode_frames, save_gif

            frames = episode_frames(record, world, every=every)
            gif = save_gif(frames, Path(tmp) / f"{stem}.gif", fps=fps, colors=colors)
            files[Path(gif).name] = Path(gif).read_bytes()
    return {
        "files": files,
        "stem": stem,
        "mean_cost": float(record.controlled_costs().mean()),
    }
