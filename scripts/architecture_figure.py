"""Draw docs/figures/architecture_step.png: the data flow of one step of the simulation core.

    python scripts/architecture_figure.py [--out docs/figures/architecture_step.png]

Boxes are the functions of one step of N episodes — ``Simulator.step`` (bot_env/sim/core.py),
then the env's ``Simulator.belief`` / ``observation`` and ``envs/info.py`` — and the modules that
hold each relation; arrows are the arrays passed between them. Drawn with matplotlib only.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

ROOT = Path(__file__).resolve().parents[1]

# (key, x, y, title, where): one box per relation, in the order of a step
BOXES = [
    ("action", 0.6, 6.0, "actions (N,)", "the agent / BOTEnv.step / BOTVectorEnv.step"),
    ("mask", 3.6, 6.0, "applied move", "mask (N, A): sim/kernels.advance_rows"),
    ("carrier", 6.6, 6.0, "carrier motion", "p + d_t + a: Simulator._advance"),
    ("targets", 9.6, 6.0, "true targets at t", "drawn at reset: sim/state.py, ncv_paths"),
    ("tl", 9.6, 4.5, "TL and stage cost", "losses_rows: sim/ + acoustics/kernels.py"),
    ("sonar", 6.6, 4.5, "sonar equation", "SE both ways, detection: PassiveSonarSensor"),
    ("h", 3.6, 4.5, "measurements", "h(x) + noise: models/sensor.measure_rows"),
    ("tma", 0.6, 4.5, "TMA filter bank", "predict / update / repair: tma/bank.py"),
    ("next_mask", 0.6, 3.0, "next masks", "sim/kernels.mask_rows (inside_limits)"),
    ("belief", 3.6, 3.0, "belief", "truth (S1-2) or TMA: Simulator.belief"),
    ("obs", 6.6, 3.0, "observation", "sim/observation.py (+ sim/features.py)"),
    ("info", 9.6, 3.0, "info / decision view", "envs/info.py, envs/decision_view.py"),
]
ARROWS = [
    ("action", "mask", "requested"),
    ("mask", "carrier", "applied"),
    ("carrier", "targets", "t + 1"),
    ("targets", "tl", "(N, K, 4)"),
    ("tl", "sonar", "C^W, C^S"),
    ("sonar", "h", "detected"),
    ("h", "tma", "z (bearing, f)"),
    ("tma", "next_mask", ""),
    ("next_mask", "belief", ""),
    ("belief", "obs", "mean, cov"),
    ("obs", "info", "obs (N, d)"),
    ("tl", "info", "cost, terms"),
]


def draw(out: Path) -> None:
    """Draw the figure to ``out`` (PNG)."""
    fig, ax = plt.subplots(figsize=(11, 5.4))
    pos = {}
    for key, x, y, title, where in BOXES:
        pos[key] = (x, y)
        ax.add_patch(
            FancyBboxPatch(
                (x - 1.2, y - 0.45),
                2.4,
                0.9,
                boxstyle="round,pad=0.05",
                facecolor="#e8f0fa" if key not in ("action", "info") else "#f6efe0",
                edgecolor="#35506e",
            )
        )
        ax.text(x, y + 0.14, title, ha="center", va="center", fontsize=10, weight="bold")
        ax.text(x, y - 0.2, where, ha="center", va="center", fontsize=6.6, wrap=True)
    for a, b, label in ARROWS:
        (x0, y0), (x1, y1) = pos[a], pos[b]
        dx, dy = x1 - x0, y1 - y0
        shrink = (1.25 if dx else 0.0, 0.5 if dy else 0.0)
        start = (
            x0 + shrink[0] * (dx > 0) - shrink[0] * (dx < 0),
            y0 + shrink[1] * (dy > 0) - shrink[1] * (dy < 0),
        )
        end = (
            x1 - shrink[0] * (dx > 0) + shrink[0] * (dx < 0),
            y1 - shrink[1] * (dy > 0) + shrink[1] * (dy < 0),
        )
        ax.add_patch(
            FancyArrowPatch(start, end, arrowstyle="-|>", mutation_scale=12, color="#35506e")
        )
        if label:
            vertical = dx == 0
            ax.text(
                (start[0] + end[0]) / 2 + (0.08 if vertical else 0.0),
                (start[1] + end[1]) / 2 + (0.0 if vertical else 0.16),
                label,
                ha="left" if vertical else "center",
                va="center",
                fontsize=7,
                color="#35506e",
            )
    ax.text(
        5.1,
        2.05,
        "one step of N episodes: Simulator.step, then Simulator.belief / observation and envs/info"
        " (rows computed apart: the single env is N = 1)",
        ha="center",
        fontsize=9,
        style="italic",
    )
    ax.set_xlim(-0.8, 11.0)
    ax.set_ylim(1.8, 6.7)
    ax.axis("off")
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=130, bbox_inches="tight")
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out", type=Path, default=ROOT / "docs" / "figures" / "architecture_step.png"
    )
    args = parser.parse_args()
    draw(args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
