"""The report's charts: regret bars with a legend, learning curves whose marks stay apart."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from agents.experiments.figures import (
    CHART_DPI,
    LABEL_GAP,
    learning_curve_figure,
    regret_figure,
    save_chart,
    spread_labels,
)

CLASSICAL = ["no_control", "greedy", "ce_mpc", "mdp", "oracle"]
ROWS = {
    "oracle": {"cost": 68.09},
    "mdp": {"regret": 0.026, "regret_ci": 0.006},
    "no_control": {"regret": 9.69, "regret_ci": 0.13},
    "greedy": {"regret": 0.50, "regret_ci": 0.05},
    "ce_mpc": {"regret": 0.025, "regret_ci": 0.007},
    "ppo": {"regret": 3.63, "regret_ci": 0.06},
}


def _close(fig):
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_regret_chart_has_a_legend_and_follows_the_order(tmp_path):
    order = ["oracle", "mdp", "no_control", "greedy", "ce_mpc", "ppo", "absent"]
    fig = regret_figure(ROWS, order, "bot_env/Scenario1-v0", classical=CLASSICAL)
    ax = fig.axes[0]
    ticks = sorted(ax.get_yticklabels(), key=lambda t: -t.get_position()[1])
    assert [t.get_text() for t in ticks] == ["mdp", "no_control", "greedy", "ce_mpc", "ppo"]
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend == [
        "the planner (mdp*)",
        "classical baselines",
        "RL policies",
        "95% CI",
        "0: the oracle",
    ]
    _close(fig)
    fig = regret_figure(ROWS, order, "x", classical=CLASSICAL)
    path = save_chart(fig, tmp_path / "sub" / "regret.png")
    assert path.read_bytes()[:4] == b"\x89PNG"


def test_regret_legend_names_only_the_colours_drawn():
    rows = {a: ROWS[a] for a in ("oracle", "greedy", "ce_mpc")}
    fig = regret_figure(rows, list(rows), "x", classical=CLASSICAL)
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "RL policies" not in legend and "the planner (mdp*)" not in legend
    assert "classical baselines" in legend
    _close(fig)


def _curves():
    rng = np.random.default_rng(0)
    steps = np.linspace(1e4, 3e5, 30)
    return {
        algo: [
            (steps, 75 - np.log1p(steps / 1e5) + rng.normal(0, 0.2, steps.size)) for _ in range(3)
        ]
        for algo in ("ppo", "dqn", "maskable_ppo")
    }


def test_learning_curve_levels_that_coincide_stay_distinguishable(tmp_path):
    levels = {"ce_mpc": 68.12, "mdp": 68.12, "oracle": 68.09}  # scenario 1: within 0.03 dB
    finals = {"ppo": (300000, 71.7), "dqn": (300000, 72.3), "maskable_ppo": (300000, 71.0)}
    fig = learning_curve_figure(_curves(), levels, "bot_env/Scenario1-v0", finals)
    ax = fig.axes[0]
    level_lines = [
        line
        for line in ax.get_lines()
        if len(set(np.asarray(line.get_ydata()).tolist())) == 1 and len(line.get_ydata()) > 2
    ]
    assert len(level_lines) == 3
    styles = {(line.get_color(), line.get_linestyle(), line.get_marker()) for line in level_lines}
    assert len(styles) == 3  # colour, line style and marker all differ
    for a, b in itertools.combinations(level_lines, 2):
        assert len({c for c in (a.get_color(), b.get_color())}) == 2
        assert a.get_linestyle() != b.get_linestyle() and a.get_marker() != b.get_marker()
        assert a.get_markevery() != b.get_markevery()  # markers alternate, never on each other
    # value labels at the right edge, spread apart although the levels coincide
    labels = [t for t in ax.texts if any(t.get_text().startswith(n) for n in levels)]
    assert len(labels) == 3
    y0, y1 = ax.get_ylim()
    spots = sorted(t.xyann[1] for t in labels)
    assert min(np.diff(spots)) >= LABEL_GAP * (y1 - y0) * 0.999
    # final policies at the same budget: markers side by side, each its own shape
    finals_drawn = [
        line
        for line in ax.get_lines()
        if line.get_linestyle() == "None" and len(line.get_xdata()) == 1
    ]
    assert len(finals_drawn) == 3
    xs = [float(line.get_xdata()[0]) for line in finals_drawn]
    assert len(set(xs)) == 3 and max(xs) - min(xs) < 0.1 * 3e5
    assert len({line.get_marker() for line in finals_drawn}) == 3
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "mdp 68.12 dB" in legend and "oracle 68.09 dB" in legend
    _close(fig)
    path = save_chart(learning_curve_figure(_curves(), levels, "x", finals), tmp_path / "lc.png")
    assert path.read_bytes()[:4] == b"\x89PNG"


def test_learning_curves_draw_each_runs_trend_and_count_the_flat_ones():
    from agents.experiments.convergence import tail_trend

    curves = _curves()
    falling = (curves["dqn"][0][0], 80 - 1e-5 * curves["dqn"][0][0])  # 0.9 dB over the tail
    curves["dqn"] = [falling, *curves["dqn"][1:]]
    trends = {a: [tail_trend(t, c) for t, c in runs] for a, runs in curves.items()}
    trends["ppo"][2] = None  # a curve too short for a trend: no line, not counted
    fig = learning_curve_figure(curves, {}, "x", trends=trends)
    ax = fig.axes[0]
    dashed = [line for line in ax.get_lines() if line.get_linestyle() == "--"]
    assert len(dashed) == 8
    slopes = {tuple(np.round(line.get_ydata(), 6)) for line in dashed}
    t = trends["dqn"][0]
    assert tuple(np.round([t.first_db, t.last_db], 6)) in slopes
    assert not t.flat and t.start_step == pytest.approx(0.7 * 3e5, abs=1)
    legend = [x.get_text() for x in fig.legends[0].get_texts()]
    n_flat = {a: sum(x.flat for x in ts if x is not None) for a, ts in trends.items()}
    assert f"dqn (3 seeds; flat {n_flat['dqn']}/3)" in legend
    assert f"ppo (3 seeds; flat {n_flat['ppo']}/2)" in legend
    assert n_flat["dqn"] <= 2
    _close(fig)


@pytest.mark.parametrize(
    ("values", "gap", "expected"),
    [
        ([1.0, 5.0, 9.0], 1.0, [1.0, 5.0, 9.0]),  # far apart: unchanged
        ([2.0, 2.0], 1.0, [1.5, 2.5]),  # equal: spread about their mean
        ([3.0, 1.0, 3.05], 1.0, [2.525, 1.0, 3.525]),  # order of the input kept
        ([0.0, 0.1, 0.2], 1.0, [-0.9, 0.1, 1.1]),
        ([], 1.0, []),
    ],
)
def test_spread_labels(values, gap, expected):
    got = spread_labels(values, gap)
    np.testing.assert_allclose(got, expected)
    s = np.sort(got)
    assert (np.diff(s) >= gap - 1e-9).all()


def _inside_figure(fig, artist) -> bool:
    """Whether ``artist`` lies inside ``fig`` as :func:`save_chart` saves it."""
    fig.set_dpi(CHART_DPI)
    fig.canvas.draw()
    box = artist.get_window_extent(fig.canvas.get_renderer())
    width, height = fig.canvas.get_width_height()
    return box.x0 >= 0 and box.y0 >= 0 and box.x1 <= width and box.y1 <= height


def test_learning_curve_legend_fits_the_figure_with_long_names():
    curves = _curves()
    from agents.experiments.convergence import tail_trend

    curves["maskable_ppo_planner"] = curves["maskable_ppo"]
    trends = {a: [tail_trend(t, c) for t, c in runs] for a, runs in curves.items()}
    finals = {a: (300000, 70.0) for a in curves}
    levels = {"ce_mpc": 68.12, "mdp": 68.12, "oracle": 68.09}
    fig = learning_curve_figure(curves, levels, "x", finals, trends)
    assert _inside_figure(fig, fig.legends[0])
    _close(fig)


def test_learning_curve_steps_go_logarithmic_when_budgets_differ_tenfold():
    curves = _curves()
    fig = learning_curve_figure(curves, {"mdp": 68.1}, "x")
    assert fig.axes[0].get_xscale() == "linear"  # every run 3e5 steps
    _close(fig)
    long_steps = np.linspace(1e4, 3e6, 300)
    curves["dqn"] = [(long_steps, 75 - np.log1p(long_steps / 1e5)) for _ in range(3)]
    finals = {"dqn": (3e6, 71.0), "ppo": (3e5, 72.0)}
    fig = learning_curve_figure(curves, {"mdp": 68.1}, "x", finals)
    ax = fig.axes[0]
    assert ax.get_xscale() == "log"
    x0, x1 = ax.get_xlim()
    assert 0 < x0 <= 1e4 and x1 >= 3e6  # every curve and marker inside
    markers = [ln for ln in ax.get_lines() if ln.get_linestyle() == "None"]
    assert sorted(float(ln.get_xdata()[0]) for ln in markers) == pytest.approx([3e5, 3e6])
    level = next(ln for ln in ax.get_lines() if set(np.asarray(ln.get_ydata())) == {68.1})
    assert np.min(level.get_xdata()) > 0  # drawable on the log axis
    _close(fig)


def test_learning_curves_say_which_episodes_each_line_is_measured_on():
    """Curves on each run's held-out episodes, levels and markers on the comparison's: the
    legend and the subtitle say so, and the legend names the dashed trend lines."""
    from agents.experiments.convergence import tail_trend

    curves = _curves()
    trends = {a: [tail_trend(t, c) for t, c in runs] for a, runs in curves.items()}
    finals = {"ppo": (300000, 71.7)}
    fig = learning_curve_figure(curves, {"mdp": 68.1, "oracle": 68.0}, "x", finals, trends)
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "curves: each run's own held-out evaluation episodes" in legend
    assert "levels, markers: this comparison's episodes" in legend
    assert "dashed: each run's trend over its last 30% of training" in legend
    title = fig.axes[0].get_title()
    assert "held-out" in title and "this comparison's episodes" in title
    assert _inside_figure(fig, fig.legends[0])
    _close(fig)
    # without trends no dashed entry; the episodes named as the caller says
    fig = learning_curve_figure(curves, {"mdp": 68.1}, "x", levels_on="episodes 5000-5099")
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert not any(t.startswith("dashed") for t in legend)
    assert "levels: episodes 5000-5099" in legend
    _close(fig)
