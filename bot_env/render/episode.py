"""Drawing an episode like the paper's Figs. 9-10 and 12-13, from its record.

Everything is drawn from an :class:`~bot_env.record.EpisodeRecord` and the world's TL fields
(:class:`~bot_env.world.World`, rebuilt from the record's scenario if not given): an episode
can be drawn after it ran, in another process, or from a saved record.

Left: the top view (x east, y north, km) with the carrier's track, the true target tracks and
the TMA estimates with their 2-sigma position ellipses. Right, top: the first target's
propagation diagram (target as source) with the carrier's (range, depth) history as white
dots. Right, bottom: the carrier's own diagram (carrier as source, at its present depth and
radiated frequency) with the target's (range, depth) marked. The carrier's diagram changes
whenever its depth does; :func:`render_frame` draws it for the present step.

Matplotlib is imported lazily (inside the functions).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from bot_env.record import EpisodeRecord
from bot_env.render.diagram import draw_tl_diagram
from bot_env.validation import as_int, fail
from bot_env.world import World

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure


@dataclass(frozen=True)
class EpisodeFigure:
    """The figure of :func:`draw_episode` and its named panels.

    Attributes
    ----------
    figure : matplotlib.figure.Figure
    top_view : matplotlib.axes.Axes
        x east / y north (km): the tracks.
    target_diagram : matplotlib.axes.Axes
        The first target's propagation diagram with the carrier's (range, depth) history.
    carrier_diagram : matplotlib.axes.Axes
        The carrier's own diagram at its latest depth, the target marked.
    """

    figure: Figure
    top_view: Axes
    target_diagram: Axes
    carrier_diagram: Axes


def check_record(record: Any) -> EpisodeRecord:
    """``record`` if it is an EpisodeRecord, else a ConfigError saying how to get one."""
    if not isinstance(record, EpisodeRecord):
        raise fail(
            "record",
            type(record).__name__,
            "an EpisodeRecord (env.unwrapped.privileged().episode_record(), or "
            "EpisodeRecord.load(path))",
        )
    return record


def _ellipse_points(mean_xy: np.ndarray, cov_xy: np.ndarray, n_sigma: float = 2.0) -> np.ndarray:
    """Boundary of the n-sigma ellipse of a 2-D Gaussian, shape (64, 2)."""
    vals, vecs = np.linalg.eigh(0.5 * (cov_xy + cov_xy.T))
    theta = np.linspace(0.0, 2.0 * np.pi, 64)
    circle = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    return mean_xy + n_sigma * (circle * np.sqrt(np.clip(vals, 0.0, None))) @ vecs.T


def draw_episode(
    record: EpisodeRecord,
    world: World | None = None,
    *,
    upto: int | None = None,
    figsize: tuple[float, float] = (13.0, 5.2),
) -> EpisodeFigure:
    """Draw an episode (or its first ``upto`` recorded times).

    Parameters
    ----------
    record : EpisodeRecord
        The episode.
    world : World, optional
        The world of the record's scenario (its TL fields); built from ``record.scenario``
        (fields from the cache) when None.
    upto : int, optional
        Number of recorded times to draw, in ``[1, record.n_times]`` (default: all): the
        figure shows the episode at recorded time ``upto - 1``.
    figsize : (float, float)
        Figure size (inches).

    Returns
    -------
    EpisodeFigure
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    rec = check_record(record)
    if upto is not None:
        rec = rec.head(as_int(upto, "upto", ge=1, le=rec.n_times))
    world = World(rec.scenario) if world is None else world
    carrier, targets, controlled = rec.carrier, rec.targets, rec.controlled
    fig = plt.figure(figsize=figsize, layout="constrained")
    grid = fig.add_gridspec(2, 2, width_ratios=[1.0, 1.5])
    ax_top = fig.add_subplot(grid[:, 0])
    ax_w = fig.add_subplot(grid[0, 1])
    ax_s = fig.add_subplot(grid[1, 1])
    _draw_top_view(ax_top, rec)
    t_min = rec.time_s[-1] / 60.0
    cost = rec.cost[controlled]
    mean_cost = f", mean cost {cost.mean():.1f} dB" if cost.size else ""
    ax_top.set_title(f"{rec.scenario.name}: t = {t_min:.0f} min{mean_cost}")

    # target 0 as source: carrier's (range, depth) history
    rng_to_t0 = np.hypot(targets[:, 0, 0] - carrier[:, 0], targets[:, 0, 2] - carrier[:, 1])
    draw_tl_diagram(
        world.cw_fields[0],
        ax=ax_w,
        colorbar=True,
        title=f"target {rec.scenario.targets[0].name} as source "
        f"({world.cw_fields[0].frequency:g} Hz); white: carrier",
    )
    ax_w.plot(rng_to_t0 / 1e3, carrier[:, 2], ".", color="white", markersize=4)
    ax_w.plot(rng_to_t0[-1] / 1e3, carrier[-1, 2], "o", color="white", markeredgecolor="black")

    # carrier as source at its present depth: target 0 marked
    zc = float(carrier[-1, 2])
    field_s = world.carrier_loss_model.field(zc)
    draw_tl_diagram(
        field_s,
        ax=ax_s,
        colorbar=True,
        title=f"carrier as source at {zc:.0f} m ({field_s.frequency:g} Hz); white: target",
    )
    ax_s.plot(
        rng_to_t0[-1] / 1e3,
        rec.scenario.targets[0].depth,
        "o",
        color="white",
        markeredgecolor="black",
    )
    return EpisodeFigure(fig, ax_top, ax_w, ax_s)


def _draw_top_view(ax: Axes, rec: EpisodeRecord) -> None:
    """Tracks in the horizontal plane: carrier, true targets, TMA estimates and 2-sigma."""
    carrier, targets, controlled = rec.carrier, rec.targets, rec.controlled
    ax.plot(carrier[:, 0] / 1e3, carrier[:, 1] / 1e3, "-", color="tab:blue", label="carrier")
    ax.plot(
        carrier[controlled, 0] / 1e3,
        carrier[controlled, 1] / 1e3,
        ".",
        color="tab:blue",
        markersize=4,
    )
    for k in range(targets.shape[1]):
        ax.plot(
            targets[:, k, 0] / 1e3,
            targets[:, k, 2] / 1e3,
            "-",
            color="tab:green",
            label="target (true)" if k == 0 else None,
        )
        ax.plot(targets[-1, k, 0] / 1e3, targets[-1, k, 2] / 1e3, "o", color="tab:green")
    if rec.tma_mean is not None and rec.tma_cov is not None:
        est = rec.tma_mean
        for k in range(est.shape[1]):
            ax.plot(
                est[:, k, 0] / 1e3,
                est[:, k, 2] / 1e3,
                "-",
                color="black",
                linewidth=1,
                label="TMA estimate" if k == 0 else None,
            )
            cov = rec.tma_cov[-1, k]
            if np.isfinite(cov).all():
                pos_cov = cov[np.ix_([0, 2], [0, 2])]
                ring = _ellipse_points(est[-1, k, [0, 2]], pos_cov)
                ax.plot(
                    ring[:, 0] / 1e3,
                    ring[:, 1] / 1e3,
                    "--",
                    color="black",
                    linewidth=1,
                    label="TMA 2-sigma" if k == 0 else None,
                )
    ax.plot(carrier[-1, 0] / 1e3, carrier[-1, 1] / 1e3, "o", color="tab:blue")
    ax.set_xlabel("x east (km)")
    ax.set_ylabel("y north (km)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best", fontsize=8)


def figure_to_rgb(fig: Figure) -> np.ndarray:
    """The figure's pixels as a uint8 array of shape (H, W, 3); closes the figure."""
    import matplotlib.pyplot as plt

    fig.canvas.draw()
    # the Agg canvas (matplotlib.use("Agg") above) has buffer_rgba; the base class does not
    rgba = np.asarray(fig.canvas.buffer_rgba())  # type: ignore[attr-defined]
    out = rgba[..., :3].copy()
    plt.close(fig)
    return out


def render_frame(record: EpisodeRecord, world: World | None = None) -> np.ndarray:
    """An episode's latest state as an RGB frame (H, W, 3) uint8 (``render_mode="rgb_array"``)."""
    return figure_to_rgb(draw_episode(record, world, figsize=(12.0, 4.8)).figure)


def save_episode_png(
    record: EpisodeRecord,
    path: str | Path,
    world: World | None = None,
    dpi: int = 100,
    **kwargs: Any,
) -> Path:
    """Draw an episode to a PNG for reports; returns the path."""
    import matplotlib.pyplot as plt

    fig = draw_episode(record, world, **kwargs).figure
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
