"""Figures of the comparison report: regret bars and RL learning curves (matplotlib, Agg)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from agents.registry import ORACLE_AGENT


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def regret_chart(
    rows: Mapping[str, dict],
    order: Sequence[str],
    env_id: str,
    path: Path,
    classical: Sequence[str] = (),
) -> Path:
    """Horizontal bars of each agent's paired regret against the oracle with its 95% CI.

    Parameters
    ----------
    rows : mapping agent -> summary row
        Rows of :func:`agents.experiments.statistics.summarize` for one env (``regret``,
        ``regret_ci``).
    order : sequence of str
        Agents in display order (missing ones and the oracle are skipped).
    env_id : str
        Title.
    path : Path
        PNG to write.
    classical : sequence of str
        Agents drawn grey (the planner ``mdp*`` is red, the rest — the RL policies — blue).
    """
    plt = _pyplot()
    names = [a for a in order if a in rows and a != ORACLE_AGENT and "regret" in rows[a]]
    vals = np.array([rows[a]["regret"] for a in names])
    errs = np.array([rows[a].get("regret_ci", 0.0) for a in names])
    fig, ax = plt.subplots(figsize=(6.4, 0.35 * len(names) + 1.2), layout="constrained")
    y = np.arange(len(names))[::-1]
    colors = [
        "tab:red" if a.startswith("mdp") else "tab:gray" if a in classical else "tab:blue"
        for a in names
    ]
    ax.barh(y, vals, xerr=errs, color=colors, alpha=0.85, capsize=3)
    for yi, v, e in zip(y, vals, errs, strict=True):
        ax.text(v + e, yi, f" {v:.2f}", va="center", fontsize=8)
    ax.set_yticks(y, names)
    ax.set_xlabel("regret against the oracle (dB per step)")
    ax.set_xlim(left=min(0.0, float(np.min(vals - errs)) if vals.size else 0.0))
    ax.set_title(env_id, fontsize=10)
    ax.grid(axis="x", alpha=0.3)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def learning_curve_chart(
    curves: Mapping[str, Sequence[tuple[np.ndarray, np.ndarray]]],
    levels: Mapping[str, float],
    env_id: str,
    path: Path,
    finals: Mapping[str, tuple[int, float]] | None = None,
) -> Path:
    """RL learning curves (mean cost per step vs training steps) against reference levels.

    Parameters
    ----------
    curves : mapping algo -> list of (steps, cost)
        One curve per training seed; drawn thin, with their mean drawn thick.
    levels : mapping agent -> float
        Horizontal lines (dB), e.g. the planner, CE-MPC and the oracle.
    env_id : str
        Title.
    path : Path
        PNG to write.
    finals : mapping algo -> (training steps, cost in dB), optional
        The final policies' mean cost on the comparison's episodes, drawn as a diamond in the
        algorithm's colour at its training budget (the curves are on each run's own
        held-out episodes, so the two can differ).
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 3.8), layout="constrained")
    finals = finals or {}
    for i, (algo, runs) in enumerate(curves.items()):
        if not runs:
            continue
        color = f"C{i}"
        for steps, cost in runs:
            ax.plot(steps, cost, color=color, alpha=0.3, linewidth=0.8)
        n = min(len(c) for _, c in runs)
        mean = np.mean([c[:n] for _, c in runs], axis=0)
        ax.plot(runs[0][0][:n], mean, color=color, linewidth=2, label=f"{algo} ({len(runs)} seeds)")
        if algo in finals:
            steps_final, cost_final = finals[algo]
            ax.plot(
                steps_final,
                cost_final,
                marker="D",
                color=color,
                markersize=7,
                markeredgecolor="black",
                linestyle="none",
            )
    styles = {"mdp": ("tab:red", "-"), "ce_mpc": ("black", ":"), ORACLE_AGENT: ("black", "--")}
    for name, level in levels.items():
        color, ls = styles.get(name, ("gray", "-."))
        ax.axhline(level, color=color, linestyle=ls, linewidth=1.2, label=f"{name} {level:.2f} dB")
    ax.set_xlabel("training steps")
    ax.set_ylabel("mean cost per step (dB)")
    ax.set_title(env_id, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
