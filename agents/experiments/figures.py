"""Figures of the comparison report: regret bars and RL learning curves (matplotlib, Agg).

The learning curves' reference levels often coincide within a line width (scenarios 1-2), so
each has its own style, their markers alternate and their labels are spread apart.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from agents.registry import ORACLE_AGENT

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from agents.experiments.convergence import TailTrend

CHART_DPI = 90

#: the RL algorithms' colours in the learning-curve chart: matplotlib's cycle without its red
#: and purple, which are the planner's and CE-MPC's levels (LEVEL_STYLES)
RL_COLORS = ("C0", "C1", "C2", "C5", "C6", "C8", "C9")

#: style of a reference level: (colour, line style, marker) per agent; others get LEVEL_OTHER
LEVEL_STYLES: dict[str, tuple[str, Any, str]] = {
    ORACLE_AGENT: ("black", "--", "x"),
    "mdp": ("tab:red", "-", "o"),
    "ce_mpc": ("tab:purple", ":", "^"),
}
LEVEL_OTHER: tuple[str, Any, str] = ("tab:gray", "-.", "s")
FINAL_MARKERS = ("D", "s", "^", "v", "P", "X", "h")  # final policy of algorithm i: [i % 7]
LEVEL_MARKS = 24  # marker positions along a level line (each level uses every 3rd, offset)
LABEL_GAP = 0.06  # minimal vertical gap between level labels, as a share of the y axis
LOG_STEPS_RATIO = 5.0  # a log step axis when the longest run is this many times the shortest
#: what the learning curves are measured on (their points: the training runs' evaluations)
CURVES_MEASURED_ON = "each run's own held-out evaluation episodes"
#: what the reference levels and the final policies' markers are measured on
LEVELS_MEASURED_ON = "this comparison's episodes"
TREND_COLOR = "0.35"  # the legend's sample of the dashed trend lines (drawn in each run's colour)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _reproducible_layout() -> Any:
    """A constrained layout whose positions are the same in every draw (the same PNG bytes)."""
    from bot_env.render.reproducible import ReproducibleLayout

    return ReproducibleLayout()


def save_chart(fig: Figure, path: Path) -> Path:
    """Write ``fig`` as a PNG at 90 dpi (its folder created), close it, return ``path``."""
    plt = _pyplot()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=CHART_DPI)
    plt.close(fig)
    return path


def _category(agent: str, classical: Sequence[str]) -> str:
    if agent.startswith("mdp"):
        return "planner"
    return "classical" if agent in classical else "RL"


CATEGORY_COLORS = {"planner": "tab:red", "classical": "tab:gray", "RL": "tab:blue"}
CATEGORY_LABELS = {
    "planner": "the planner (mdp*)",
    "classical": "classical baselines",
    "RL": "RL policies",
}


def regret_figure(
    rows: Mapping[str, dict], order: Sequence[str], env_id: str, classical: Sequence[str] = ()
) -> Figure:
    """Horizontal bars of each agent's paired regret against the oracle with its 95% CI.

    Parameters
    ----------
    rows : mapping agent -> summary row
        Rows of :func:`agents.experiments.statistics.summarize` for one env.
    order : sequence of str
        Agents in display order, top to bottom (missing ones and the oracle are skipped).
    env_id : str
        Title.
    classical : sequence of str
        Agents drawn grey (the planner ``mdp*`` red, the RL policies blue).
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    plt = _pyplot()
    names = [a for a in order if a in rows and a != ORACLE_AGENT and "regret" in rows[a]]
    vals = np.array([rows[a]["regret"] for a in names], dtype=float)
    errs = np.array([rows[a].get("regret_ci", 0.0) for a in names], dtype=float)
    errs = np.where(np.isfinite(errs), errs, 0.0)
    height = 0.35 * len(names) + 1.6
    fig, ax = plt.subplots(figsize=(6.4, height), layout=_reproducible_layout())
    y = np.arange(len(names))[::-1]
    cats = [_category(a, classical) for a in names]
    ax.barh(y, vals, xerr=errs, color=[CATEGORY_COLORS[c] for c in cats], alpha=0.85, capsize=3)
    for yi, v, e in zip(y, vals, errs, strict=True):
        ax.text(v + e, yi, f" {v:.2f}", va="center", fontsize=8)
    ax.axvline(0.0, color="black", linewidth=0.8)
    ax.set_yticks(y, names)
    ax.set_xlabel("regret against the oracle (dB per step)")
    lo = min(0.0, float(np.min(vals - errs))) if vals.size else 0.0
    hi = max(0.0, float(np.max(vals + errs))) if vals.size else 1.0
    ax.set_xlim(lo, hi + 0.12 * (hi - lo) + 1e-9)  # room for the value labels
    ax.set_title(env_id, fontsize=10)
    ax.grid(axis="x", alpha=0.3)
    handles: list = [
        Patch(color=CATEGORY_COLORS[c], alpha=0.85, label=CATEGORY_LABELS[c])
        for c in CATEGORY_COLORS
        if c in cats
    ]
    handles.append(
        Line2D([], [], color="black", marker="|", markersize=8, linewidth=1, label="95% CI")
    )
    handles.append(Line2D([], [], color="black", linewidth=0.8, label="0: the oracle"))
    fig.legend(handles=handles, loc="outside lower center", ncol=3, fontsize=8, frameon=False)
    return fig


def spread_labels(values: Sequence[float], gap: float) -> np.ndarray:
    """Label positions near ``values`` and at least ``gap`` apart, in the order of ``values``.

    Values closer than ``gap`` form groups spread ``gap`` apart around their mean, so an
    isolated value keeps its own position.

    Parameters
    ----------
    values : sequence of float
        Where the labels would go (e.g. levels in dB).
    gap : float
        Minimal distance between two labels (same unit), >= 0.

    Returns
    -------
    np.ndarray, shape (len(values),)
    """
    v = np.asarray(values, dtype=float)
    order = np.argsort(v, kind="stable")
    s = v[order]

    def centre(g: list[int]) -> float:
        return float(np.mean(s[g]))

    groups: list[list[int]] = []
    for i in range(len(s)):
        groups.append([i])
        while len(groups) > 1:  # merge the last two groups while they overlap
            a, b = groups[-2], groups[-1]
            top_a = centre(a) + gap * (len(a) - 1) / 2
            bottom_b = centre(b) - gap * (len(b) - 1) / 2
            if bottom_b - top_a >= gap:
                break
            groups[-2:] = [a + b]
    out = np.empty_like(s)
    for g in groups:
        out[g] = centre(g) + gap * (np.arange(len(g)) - (len(g) - 1) / 2)
    result = np.empty_like(v)
    result[order] = out
    return result


def learning_curve_figure(
    curves: Mapping[str, Sequence[tuple[np.ndarray, np.ndarray]]],
    levels: Mapping[str, float],
    env_id: str,
    finals: Mapping[str, tuple[int, float]] | None = None,
    trends: Mapping[str, Sequence[TailTrend | None]] | None = None,
    *,
    curves_on: str = CURVES_MEASURED_ON,
    levels_on: str = LEVELS_MEASURED_ON,
) -> Figure:
    """RL learning curves (mean cost per step vs training steps) against reference levels.

    The curves and the levels are usually measured on different episodes (each training
    run's held-out evaluation episodes, the comparison's episodes): the subtitle and the
    legend say which line is measured on which, and what the dashed lines are.

    Parameters
    ----------
    curves : mapping algo -> list of (steps, cost)
        One curve per training seed; drawn thin, with their mean drawn thick.
    levels : mapping agent -> float
        Horizontal lines (dB), e.g. the planner, CE-MPC and the oracle (``LEVEL_STYLES``),
        each named with its value at the right edge.
    env_id : str
        Title.
    finals : mapping algo -> (training steps, cost in dB), optional
        The final policies' mean cost on the comparison's episodes, drawn at the training
        budget (one marker shape per algorithm, ``FINAL_MARKERS``).
    trends : mapping algo -> list of TailTrend or None, optional
        Each run's :func:`~agents.experiments.convergence.tail_trend` (in the order of
        ``curves[algo]``), drawn dashed; the legend counts the flat runs ("flat k/n") and
        names the dashed lines.
    curves_on, levels_on : str
        The episodes the curves and the levels (and the final markers) are measured on, as
        the subtitle and the legend name them.

    Notes
    -----
    When the longest run is ``LOG_STEPS_RATIO`` times the shortest (DQN at 3·10⁷ steps beside
    MaskablePPO at 3·10⁶), the step axis is logarithmic, else linear from 0.
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.2, 4.2), layout=_reproducible_layout())
    finals = finals or {}
    drawn = [(i, algo, runs) for i, (algo, runs) in enumerate(curves.items()) if runs]
    handles, x_max = _draw_runs(ax, drawn, finals, trends or {})
    handles += _what_is_drawn(drawn, finals, trends or {}, curves_on, levels_on, bool(levels))
    axis = _step_axis(drawn, finals, x_max)
    _draw_finals(ax, drawn, finals, axis)
    handles += _draw_levels(ax, levels, axis)
    _finish_axes(ax, axis, env_id)
    if drawn:
        others = _level_words(bool(levels), any(algo in finals for _, algo, _ in drawn))
        measured = f"curves: {curves_on}" + (f"; {others}: {levels_on}" if others else "")
        ax.set_title(f"{env_id}\n{measured}", fontsize=8)
    _label_levels(fig, ax, levels)
    # two columns: the entries ("maskable_ppo_planner (3 seeds; flat 3/3); marker: final")
    # are too long for three in the figure's width
    fig.legend(handles=handles, loc="outside lower center", ncol=2, fontsize=7, frameon=False)
    return fig


#: the curves of the drawn algorithms: (index among all curves, algorithm, its runs)
_Drawn = Sequence[tuple[int, str, Sequence[tuple[np.ndarray, np.ndarray]]]]


@dataclass(frozen=True)
class _StepAxis:
    """The step axis of a learning-curve chart: logarithmic or linear, and its range."""

    log_x: bool
    x_min: float
    x_max: float

    def dodged(self, budget: float, offset: float) -> float:
        """``budget`` moved sideways by ``offset`` (a share of the axis' width)."""
        if self.log_x:
            return budget * (self.x_max / self.x_min) ** offset
        return budget + offset * self.x_max

    def marks(self) -> np.ndarray:
        """The ``LEVEL_MARKS`` marker positions along a level line."""
        if self.log_x:
            return np.geomspace(self.x_min, self.x_max, LEVEL_MARKS)
        return np.linspace(0.0, self.x_max, LEVEL_MARKS)


def _draw_runs(
    ax: Any,
    drawn: _Drawn,
    finals: Mapping[str, tuple[int, float]],
    trends: Mapping[str, Sequence[TailTrend | None]],
) -> tuple[list, float]:
    """Each run thin, each algorithm's mean thick, the trends dashed; handles and largest step."""
    from matplotlib.lines import Line2D

    handles: list = []
    x_max = 1.0
    for i, algo, runs in drawn:
        color = RL_COLORS[i % len(RL_COLORS)]
        for steps, cost in runs:
            ax.plot(steps, cost, color=color, alpha=0.3, linewidth=0.8)
            if len(steps):
                x_max = max(x_max, float(np.max(steps)))
        n = min(len(c) for _, c in runs)
        mean = np.mean([c[:n] for _, c in runs], axis=0)
        (line,) = ax.plot(runs[0][0][:n], mean, color=color, linewidth=2)
        fitted = [t for t in trends.get(algo, []) if t is not None]
        for t in fitted:
            ax.plot(
                [t.start_step, t.end_step],
                [t.first_db, t.last_db],
                color=color,
                linestyle="--",
                linewidth=1.4,
                zorder=3,
            )
        flat = f"; flat {sum(t.flat for t in fitted)}/{len(fitted)}" if fitted else ""
        final = algo in finals
        marker = FINAL_MARKERS[i % len(FINAL_MARKERS)] if final else None
        handle = Line2D([], [], color=color, linewidth=2, marker=marker, markeredgecolor="black")
        handle.set_label(f"{algo} ({len(runs)} seeds{flat})" + ("; marker: final" if final else ""))
        handles.append(handle)
    return handles, x_max


def _what_is_drawn(
    drawn: _Drawn,
    finals: Mapping[str, tuple[int, float]],
    trends: Mapping[str, Sequence[TailTrend | None]],
    curves_on: str,
    levels_on: str,
    has_levels: bool,
) -> list:
    """Legend entries saying what the lines are and which episodes each is measured on."""
    from matplotlib.lines import Line2D

    from agents.experiments.convergence import TAIL_SHARE

    if not drawn:
        return []
    handles: list = [
        Line2D([], [], color=TREND_COLOR, linewidth=2, label=f"curves: {curves_on}"),
    ]
    if any(t is not None for ts in trends.values() for t in ts):
        handles.append(
            Line2D(
                [],
                [],
                color=TREND_COLOR,
                linestyle="--",
                linewidth=1.4,
                label=f"dashed: each run's trend over its last {TAIL_SHARE:.0%} of training",
            )
        )
    others = _level_words(has_levels, any(algo in finals for _, algo, _ in drawn))
    if others:
        handles.append(Line2D([], [], color="none", label=f"{others}: {levels_on}"))
    return handles


def _level_words(has_levels: bool, has_finals: bool) -> str:
    """What is measured on the comparison's episodes: "levels, markers", "levels", ... or ""."""
    return ", ".join(w for w, drawn in (("levels", has_levels), ("markers", has_finals)) if drawn)


def _step_axis(drawn: _Drawn, finals: Mapping[str, tuple[int, float]], x_max: float) -> _StepAxis:
    """Logarithmic when the longest run is ``LOG_STEPS_RATIO`` times the shortest, else linear."""
    x_max = max([x_max] + [float(s) for s, _ in finals.values()])
    run_steps = [np.asarray(s, dtype=float) for _, _, runs in drawn for s, _ in runs if len(s)]
    run_ends = [float(s.max()) for s in run_steps]
    positive = [float(s[s > 0].min()) for s in run_steps if np.any(s > 0)]
    log_x = bool(run_ends) and bool(positive) and x_max >= LOG_STEPS_RATIO * min(run_ends)
    x_min = min(positive) if log_x else 0.0
    return _StepAxis(log_x, x_min, x_max)


def _draw_finals(
    ax: Any, drawn: _Drawn, finals: Mapping[str, tuple[int, float]], axis: _StepAxis
) -> None:
    """The final policies' markers, those of a shared budget spread sideways."""
    by_budget: dict[float, list[tuple[int, str]]] = {}
    for i, algo, _ in drawn:
        if algo in finals:
            by_budget.setdefault(float(finals[algo][0]), []).append((i, algo))
    for budget, group in by_budget.items():
        for j, (i, algo) in enumerate(group):
            x = axis.dodged(budget, 0.018 * (j - (len(group) - 1) / 2))
            ax.plot(
                x,
                finals[algo][1],
                marker=FINAL_MARKERS[i % len(FINAL_MARKERS)],
                color=RL_COLORS[i % len(RL_COLORS)],
                markersize=7,
                markeredgecolor="black",
                linestyle="none",
                zorder=5,
            )


def _draw_levels(ax: Any, levels: Mapping[str, float], axis: _StepAxis) -> list:
    """The reference levels, markers alternating along coincident lines; their legend handles."""
    from matplotlib.lines import Line2D

    xs = axis.marks()
    handles: list = []
    for j, name in enumerate(levels):
        color, ls, marker = LEVEL_STYLES.get(name, LEVEL_OTHER)
        face = "none" if marker not in ("x", "+") else color
        style = {"color": color, "linestyle": ls, "marker": marker, "markerfacecolor": face}
        ax.plot(
            xs,
            np.full_like(xs, levels[name]),
            linewidth=1.3,
            markersize=5,
            markevery=(j % 3, 3),
            zorder=4,
            **style,
        )
        handles.append(Line2D([], [], label=f"{name} {levels[name]:.2f} dB", **style))
    return handles


def _finish_axes(ax: Any, axis: _StepAxis, env_id: str) -> None:
    """The step axis' scale and limits, the labels, the title and the grid."""
    if axis.log_x:
        ax.set_xscale("log")
        ax.set_xlim(axis.dodged(axis.x_min, -0.02), axis.dodged(axis.x_max, 0.04))
    else:
        ax.set_xlim(-0.02 * axis.x_max, 1.04 * axis.x_max)
    ax.set_xlabel("training steps" + (" (log scale)" if axis.log_x else ""))
    ax.set_ylabel("mean cost per step (dB)")
    ax.set_title(env_id, fontsize=10)
    ax.grid(alpha=0.3)


def _label_levels(fig: Figure, ax: Any, levels: Mapping[str, float]) -> None:
    """Each level's name and value at the right edge, the labels spread apart where close."""
    from matplotlib.transforms import blended_transform_factory

    names = list(levels)
    if not names:
        return
    fig.canvas.draw()  # settle the y limits before placing the labels
    y0, y1 = ax.get_ylim()
    values = [levels[n] for n in names]
    spots = spread_labels(values, LABEL_GAP * (y1 - y0))
    trans = blended_transform_factory(ax.transAxes, ax.transData)
    for name, value, spot in zip(names, values, spots, strict=True):
        color = LEVEL_STYLES.get(name, LEVEL_OTHER)[0]
        ax.annotate(
            f"{name} {value:.2f}",
            xy=(1.0, value),
            xycoords=trans,
            xytext=(1.02, spot),
            textcoords=trans,
            fontsize=7,
            color=color,
            va="center",
            annotation_clip=False,
            arrowprops={"arrowstyle": "-", "color": color, "linewidth": 0.6},
        )
