"""Drawing an episode like the paper's Figs. 9-10 and 12-13.

Left: the top view (x east, y north, km) with the carrier's track, the true target tracks and
the TMA estimates with their 2-sigma position ellipses. Right, top: the first target's
propagation diagram (target as source) with the carrier's (range, depth) history as white
dots. Right, bottom: the carrier's own diagram (carrier as source, at its present depth and
radiated frequency) with the target's (range, depth) marked. The carrier's diagram changes
whenever its depth does; :func:`render_frame` draws it for the present step.

Matplotlib is imported lazily (inside the functions).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from bot_env.render.diagram import draw_tl_diagram
from bot_env.validation import as_int

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from bot_env.envs.bot_env import BOTEnv


def _ellipse_points(mean_xy: np.ndarray, cov_xy: np.ndarray, n_sigma: float = 2.0) -> np.ndarray:
    """Boundary of the n-sigma ellipse of a 2-D Gaussian, shape (64, 2)."""
    vals, vecs = np.linalg.eigh(0.5 * (cov_xy + cov_xy.T))
    theta = np.linspace(0.0, 2.0 * np.pi, 64)
    circle = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    return mean_xy + n_sigma * (circle * np.sqrt(np.clip(vals, 0.0, None))) @ vecs.T


def draw_episode(env: BOTEnv, *, upto: int | None = None, figsize=(13.0, 5.2)) -> Figure:
    """Draw the env's episode so far (or its first ``upto`` recorded times).

    Parameters
    ----------
    env : BOTEnv
        An env after ``reset`` (and any number of steps); its ``history`` is drawn.
    upto : int, optional
        Number of recorded times to draw, in ``[1, len(env.history["time_s"])]`` (default:
        all): the figure shows the episode at recorded time ``upto - 1``.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    h = env.history
    n_all = len(h["time_s"])
    n = n_all if upto is None else as_int(upto, "upto", ge=1, le=n_all)
    carrier = np.array(h["carrier"][:n])
    targets = np.array(h["targets"][:n])
    controlled = np.array(h["controlled"][:n], dtype=bool)
    fig = plt.figure(figsize=figsize, layout="constrained")
    grid = fig.add_gridspec(2, 2, width_ratios=[1.0, 1.5])
    ax_top = fig.add_subplot(grid[:, 0])
    ax_w = fig.add_subplot(grid[0, 1])
    ax_s = fig.add_subplot(grid[1, 1])

    # top view
    ax_top.plot(carrier[:, 0] / 1e3, carrier[:, 1] / 1e3, "-", color="tab:blue", label="carrier")
    ax_top.plot(
        carrier[controlled, 0] / 1e3,
        carrier[controlled, 1] / 1e3,
        ".",
        color="tab:blue",
        markersize=4,
    )
    for k in range(targets.shape[1]):
        ax_top.plot(
            targets[:, k, 0] / 1e3,
            targets[:, k, 2] / 1e3,
            "-",
            color="tab:green",
            label="target (true)" if k == 0 else None,
        )
        ax_top.plot(targets[-1, k, 0] / 1e3, targets[-1, k, 2] / 1e3, "o", color="tab:green")
    means = [m for m in h["tma_mean"][:n] if m is not None]
    if means:
        est = np.array(h["tma_mean"][:n], dtype=float)
        for k in range(est.shape[1]):
            ax_top.plot(
                est[:, k, 0] / 1e3,
                est[:, k, 2] / 1e3,
                "-",
                color="black",
                linewidth=1,
                label="TMA estimate" if k == 0 else None,
            )
            cov = h["tma_cov"][n - 1][k]
            if np.isfinite(cov).all():
                pos_cov = cov[np.ix_([0, 2], [0, 2])]
                ring = _ellipse_points(est[-1, k, [0, 2]], pos_cov)
                ax_top.plot(
                    ring[:, 0] / 1e3,
                    ring[:, 1] / 1e3,
                    "--",
                    color="black",
                    linewidth=1,
                    label="TMA 2-sigma" if k == 0 else None,
                )
    ax_top.plot(carrier[-1, 0] / 1e3, carrier[-1, 1] / 1e3, "o", color="tab:blue")
    ax_top.set_xlabel("x east (km)")
    ax_top.set_ylabel("y north (km)")
    ax_top.set_aspect("equal", adjustable="datalim")
    ax_top.legend(loc="best", fontsize=8)
    t_min = h["time_s"][n - 1] / 60.0
    cost = np.array(h["cost"][:n])[controlled]
    mean_cost = f", mean cost {cost.mean():.1f} dB" if cost.size else ""
    ax_top.set_title(f"{env.scenario.name}: t = {t_min:.0f} min{mean_cost}")

    # target 0 as source: carrier's (range, depth) history
    world = env.world
    rng_to_t0 = np.hypot(targets[:, 0, 0] - carrier[:, 0], targets[:, 0, 2] - carrier[:, 1])
    draw_tl_diagram(
        world.cw_fields[0],
        ax=ax_w,
        colorbar=True,
        title=f"target {env.scenario.targets[0].name} as source "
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
        env.scenario.targets[0].depth,
        "o",
        color="white",
        markeredgecolor="black",
    )
    return fig


def figure_to_rgb(fig: Figure) -> np.ndarray:
    """The figure's pixels as a uint8 array of shape (H, W, 3); closes the figure."""
    import matplotlib.pyplot as plt

    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba())
    out = rgba[..., :3].copy()
    plt.close(fig)
    return out


def render_frame(env: BOTEnv) -> np.ndarray:
    """The env's present state as an RGB frame (H, W, 3) uint8 (``render_mode="rgb_array"``)."""
    return figure_to_rgb(draw_episode(env, figsize=(12.0, 4.8)))


def save_episode_png(env: BOTEnv, path: str | Path, dpi: int = 100, **kwargs: Any) -> Path:
    """Draw the env's episode to a PNG for reports; returns the path."""
    import matplotlib.pyplot as plt

    fig = draw_episode(env, **kwargs)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
