"""The episode figure (``draw_episode``) and the zoomed TL diagram: what each panel shows."""

from __future__ import annotations

import dataclasses
import logging

import gymnasium as gym
import numpy as np
import pytest

import bot_env  # noqa: F401  (registers the envs)
from bot_env.render.checks import check_reference
from bot_env.render.episode import draw_episode
from bot_env.render.quantities import cost_by_depth, ellipse_times, ranges_m
from bot_env.validation import ConfigError


def _episode(scenario: int, agent: str = "no_control", seed: int = 0):
    """(record, world) of one episode of ``agent`` in scenario ``scenario``."""
    from agents.experiments.evaluation import play_episode
    from agents.registry import make_agent

    env = gym.make(f"bot_env/Scenario{scenario}-v0")
    _, record = play_episode(env, make_agent(agent, env, seed), seed)
    return record, env.unwrapped.world


@pytest.fixture(scope="module")
def s1():
    return _episode(1, "greedy")  # known target, no TMA, depth changes


@pytest.fixture(scope="module")
def s2():
    return _episode(2)  # two targets


@pytest.fixture(scope="module")
def s3():
    return _episode(3)  # TMA with a prefix


@pytest.fixture(scope="module")
def s4():
    return _episode(4)  # detect-and-hide


def _lines(ax, gid):
    return [line for line in ax.get_lines() if line.get_gid() == gid]


def _close(drawn):
    import matplotlib.pyplot as plt

    plt.close(drawn.figure)


def test_a_record_without_tma_draws_without_ellipses(s1):
    record, world = s1
    assert record.tma_mean is None
    assert ellipse_times(record, record.n_times, 1) == []
    drawn = draw_episode(record, world)
    assert not _lines(drawn.top_view, "tma-ellipse")
    assert not _lines(drawn.top_view, "tma-estimate")
    labels = [t.get_text() for t in drawn.top_view.get_legend().get_texts()]
    assert not any("TMA" in t for t in labels)
    assert "start" in labels and "end" in labels
    _close(drawn)


def test_tma_ellipses_along_the_track_not_only_the_last(s3):
    record, world = s3
    drawn = draw_episode(record, world, ellipse_every=5)
    rings = _lines(drawn.top_view, "tma-ellipse")
    pairs = ellipse_times(record, record.n_times, 5)
    assert len(rings) == len(pairs) >= 5
    times = sorted({i for i, _ in pairs})
    assert times[-1] == record.n_times - 1 and times[0] < record.n_times // 2
    assert all(i % 5 == 0 for i in times[:-1])
    # each ring is centred on the estimate of its time
    for ring, (i, k) in zip(rings, pairs, strict=True):
        centre = np.mean(ring.get_xydata()[:-1], axis=0)
        np.testing.assert_allclose(centre, record.tma_mean[i, k, [0, 2]] / 1e3, atol=1e-6)
    # the latest one is drawn bold
    assert rings[-1].get_linewidth() > rings[0].get_linewidth()
    _close(drawn)


def test_two_targets_draw_two_tl_panels(s2):
    record, world = s2
    drawn = draw_episode(record, world)
    assert len(drawn.tl_panels) == 2 and drawn.cs_panels == ()
    for ax, tgt in zip(drawn.tl_panels, record.scenario.targets, strict=True):
        assert tgt.name in ax.get_title()
        assert _lines(ax, "carrier-range-depth")
    # both targets' tracks in the top view, both C^W in the cost panel
    assert len(_lines(drawn.top_view, "target-track")) == 2
    costs = [t.get_text() for t in drawn.cost_panel.get_legend().get_texts()]
    assert sum("$C^W$" in t for t in costs) == 2
    _close(drawn)


def test_detect_and_hide_adds_each_targets_cs_panel(s4):
    record, world = s4
    drawn = draw_episode(record, world)
    assert len(drawn.tl_panels) == 1 and len(drawn.cs_panels) == 1
    assert "$C^S$" in drawn.cs_panels[0].get_title()
    assert f"{world.carrier_loss_model.frequency:g} Hz" in drawn.cs_panels[0].get_title()
    _close(drawn)


@pytest.mark.parametrize("name", ["s1", "s2", "s3", "s4"])
def test_the_zoom_window_contains_the_track(name, request):
    record, world = request.getfixturevalue(name)
    drawn = draw_episode(record, world)
    r_km = ranges_m(record) / 1e3
    for k, ax in enumerate(drawn.tl_panels):
        lo, hi = ax.get_xlim()
        assert lo <= r_km[:, k].min() and r_km[:, k].max() <= hi
        assert hi < world.cw_fields[k].max_range / 1e3  # zoomed, not the whole field
        bottom, top = ax.get_ylim()
        assert top == 0.0 and bottom >= record.carrier[:, 2].max()
        assert bottom < world.cw_fields[k].max_depth  # the operating depths, not the floor
        # the carrier's (range, depth) history is drawn, all of it inside the window
        (line,) = _lines(ax, "carrier-range-depth")
        np.testing.assert_allclose(line.get_xdata(), r_km[:, k])
    _close(drawn)


def test_depth_panel_strip_is_the_cost_of_each_depth(s4):
    """The strip under the carrier's depth line is the cost the carrier received."""
    record, world = s4
    at_carrier = cost_by_depth(record, world, record.carrier[:, 2][None, :])
    np.testing.assert_allclose(at_carrier[0], record.cost, atol=1e-9)
    strip = cost_by_depth(record, world, np.array([50.0, 300.0]))
    assert strip.shape == (2, record.n_times) and np.isfinite(strip).all()


def test_reference_record_and_reference_costs(s3):
    from agents.experiments.evaluation import play_episode
    from agents.registry import make_agent

    record, world = s3
    env = gym.make("bot_env/Scenario3-v0")
    _, oracle = play_episode(env, make_agent("oracle", env, 0), 0)
    drawn = draw_episode(
        record, world, reference=oracle, label="no_control", reference_label="oracle"
    )
    (cost,) = _lines(drawn.cost_panel, "reference-cost")
    np.testing.assert_array_equal(cost.get_ydata(), oracle.cost)
    assert _lines(drawn.top_view, "reference-track") and _lines(
        drawn.depth_panel, "reference-depth"
    )
    legend = [t.get_text() for t in drawn.cost_panel.get_legend().get_texts()]
    assert "oracle" in legend and "no_control ($C^W$)" in legend
    assert "oracle" in drawn.cost_panel.get_title()
    _close(drawn)
    # only its costs, one per controlled step: drawn in the cost panel at the controlled times
    drawn = draw_episode(record, world, reference=oracle.controlled_costs())
    (cost,) = _lines(drawn.cost_panel, "reference-cost")
    y = np.asarray(cost.get_ydata())
    np.testing.assert_array_equal(y[record.controlled], oracle.controlled_costs())
    assert np.isnan(y[~record.controlled]).all()
    assert not _lines(drawn.top_view, "reference-track")
    _close(drawn)


def test_upto_draws_the_episode_so_far_on_the_whole_episodes_axes(s3):
    record, world = s3
    whole = draw_episode(record, world)
    part = draw_episode(record, world, upto=10)
    (track,) = _lines(part.top_view, "carrier-track")
    assert len(track.get_xdata()) == 10
    (depth,) = _lines(part.depth_panel, "carrier-depth")
    assert len(depth.get_xdata()) == 10
    assert "t = 9 min" in part.top_view.get_title()
    for a, b in [
        (whole.top_view, part.top_view),
        (whole.depth_panel, part.depth_panel),
        (whole.cost_panel, part.cost_panel),
        (whole.tl_panels[0], part.tl_panels[0]),
    ]:
        assert a.get_xlim() == b.get_xlim() and a.get_ylim() == b.get_ylim()
    _close(whole)
    _close(part)


def test_drawing_logs_no_matplotlib_warning(s2, tmp_path, caplog):
    """No 'Ignoring fixed limits to fulfill fixed data aspect' (the top view's equal axes)."""
    from bot_env.render.episode import save_episode_png

    with caplog.at_level(logging.WARNING):
        save_episode_png(s2[0], tmp_path / "ep.png", s2[1], dpi=40)
    assert not [r for r in caplog.records if r.name.startswith("matplotlib")]


def test_bad_inputs_raise_config_error(s1, s2, s3):
    record, world = s1
    with pytest.raises(ConfigError, match="record: got 'dict'"):
        draw_episode({"carrier": []})
    short = dataclasses.replace(record, cost=record.cost[:-1])
    with pytest.raises(ConfigError, match=r"record\.cost: got 'shape \(40,\)'"):
        draw_episode(short, world)
    with pytest.raises(ConfigError, match="reference: got \"scenario 'scenario2'\""):
        draw_episode(record, world, reference=s2[0])
    with pytest.raises(ConfigError, match=r"reference: got 'shape \(7,\)'.*41 values"):
        draw_episode(record, world, reference=np.zeros(7))
    with pytest.raises(ConfigError, match="reference: got 'non-finite costs'"):
        draw_episode(record, world, reference=np.full(record.n_times, np.nan))
    with pytest.raises(ConfigError, match="world: got \"the world of scenario 'scenario3'\""):
        draw_episode(record, s3[1])
    with pytest.raises(ConfigError, match="figsize"):
        draw_episode(record, world, figsize=(0.0, 4.0))
    with pytest.raises(ConfigError, match="ellipse_every: got 0"):
        draw_episode(record, world, ellipse_every=0)
    other_seed = dataclasses.replace(record, seed=99)
    with pytest.raises(ConfigError, match="reference: got 'seed 99'"):
        check_reference(other_seed, record)


def test_tl_diagram_window(s1):
    import matplotlib.pyplot as plt

    from bot_env.render.diagram import check_window, draw_tl_diagram

    field = s1[1].cw_fields[0]
    fig = draw_tl_diagram(field, range_window_km=(2.0, 10.0), max_depth=400.0)
    ax = fig.axes[0]
    assert ax.get_xlim() == (2.0, 10.0) and ax.get_ylim() == (400.0, 0.0)
    plt.close(fig)
    assert check_window(field) == (0.0, field.max_range / 1e3, field.max_depth)
    assert check_window(field, max_depth=1e6)[2] == field.max_depth
    for bad in [(5.0, 5.0), (-1.0, 3.0), (0.0, 1e3), "far", (1.0,), (float("nan"), 2.0)]:
        with pytest.raises(ConfigError, match="range_window_km: got"):
            check_window(field, bad)
    with pytest.raises(ConfigError, match="max_depth: got"):
        check_window(field, None, 0.0)


def _legend_texts(ax):
    return [t.get_text() for t in ax.get_legend().get_texts()]


def test_the_figure_names_the_drawn_agent(s1):
    """The carrier's line and the means carry the agent's name, not "episode"."""
    record, world = s1
    drawn = draw_episode(record, world, label="greedy")
    assert "carrier (greedy)" in _legend_texts(drawn.top_view)
    assert "greedy ($C^W$)" in _legend_texts(drawn.cost_panel)
    assert "mean: greedy " in drawn.cost_panel.get_title()
    _close(drawn)
    # without a name: just "carrier"; a model's path shown without its folders
    drawn = draw_episode(record, world)
    texts = _legend_texts(drawn.top_view) + _legend_texts(drawn.cost_panel)
    assert "carrier" in texts and not any("episode" in t for t in texts)
    assert "mean: carrier " in drawn.cost_panel.get_title()
    _close(drawn)
    drawn = draw_episode(record, world, label="ppo:models/ppo/bot_env_Scenario1-v0/0.zip")
    assert "carrier (ppo:0.zip)" in _legend_texts(drawn.top_view)
    _close(drawn)


def _capture_drawn_legends(monkeypatch):
    """Wrap ``draw_episode`` so that every figure's legend texts are kept, in drawing order."""
    import bot_env.render.episode as episode

    seen: list[list[str]] = []
    original = episode.draw_episode

    def wrapped(*args, **kwargs):
        drawn = original(*args, **kwargs)
        seen.append(_legend_texts(drawn.top_view) + _legend_texts(drawn.cost_panel))
        return drawn

    monkeypatch.setattr(episode, "draw_episode", wrapped)
    return seen


def test_bot_eval_figures_name_the_agent(s1, tmp_path, monkeypatch):
    from agents.cli.evaluate import _episode_figures

    record, _ = s1
    seen = _capture_drawn_legends(monkeypatch)
    env_id = "bot_env/Scenario1-v0"
    figures = _episode_figures({(env_id, "greedy", 0): record}, [env_id], "greedy", 0, tmp_path, {})
    assert (tmp_path / figures[env_id]).is_file()
    assert len(seen) == 1 and "carrier (greedy)" in seen[0] and "greedy ($C^W$)" in seen[0]


def test_the_comparisons_media_name_the_agent(s1, monkeypatch):
    from agents.experiments.media import episode_media

    record, _ = s1
    seen = _capture_drawn_legends(monkeypatch)
    episode_media(record, "x", animate=True, fps=2, every=40, label="greedy")
    assert len(seen) == 3  # the PNG and the GIF's frames at times 0 and 40
    assert all("carrier (greedy)" in texts for texts in seen)


@pytest.fixture(scope="module")
def s5():
    return _episode(5, "mdp")  # detect-and-hide with a towed-array target: costs below 40 dB


def test_the_depth_strip_has_its_own_cost_colour_bar(s5):
    """Not the TL bar's 40-120 dB: scenario 5's costs below 40 dB are not all one colour."""
    from bot_env.render.layout import strip_depths

    record, world = s5
    drawn = draw_episode(record, world)
    (mesh,) = drawn.depth_panel.collections
    strip = cost_by_depth(record, world, strip_depths(world, drawn.depth_panel.get_ylim()[0]))
    lo, hi = float(np.nanmin(strip)), float(np.nanmax(strip))
    assert lo < 40.0  # scenario 5's costs: below the TL scale
    norm = drawn.cost_colorbar.mappable.norm
    assert mesh.norm.vmin == norm.vmin and mesh.norm.vmax == norm.vmax
    assert norm.vmin <= lo < norm.vmin + 5.0 and hi <= norm.vmax < hi + 5.0
    assert drawn.cost_colorbar.ax.get_ylabel() == "stage cost (dB)"
    assert drawn.colorbar.ax.get_ylabel() == "TL (dB)"
    tl = drawn.colorbar.mappable.norm
    assert (tl.vmin, tl.vmax) == (40.0, 120.0)
    # the cells below 40 dB keep their values' colours: more than one
    below = np.asarray(mesh.get_array()).ravel()
    assert len(np.unique(mesh.to_rgba(below[below < 40.0]), axis=0)) > 10
    _close(drawn)


def _targets_scenario(n_targets: int, kind: str = "detection") -> dict:
    """Scenario 2 with ``n_targets`` targets (its two repeated, 300 Hz at 500 m and 100 m)."""
    import copy

    from bot_env.scenario.loading import read_scenario_dict

    d = copy.deepcopy(read_scenario_dict("scenario2"))
    targets = []
    for i in range(n_targets):
        t = copy.deepcopy(d["targets"][i % 2])
        t["name"] = f"T{i + 1}"
        t["initial_mean"][2] += 2000.0 * (i // 2)  # apart in the top view
        targets.append(t)
    d["name"] = f"scenario2_{n_targets}targets"
    d["targets"] = targets
    d["cost"] = {"kind": kind, "weights": [1.0 / n_targets] * n_targets}
    return d


@pytest.mark.parametrize("n_targets", [4, 5])
def test_four_and_more_targets_draw_a_field_panel_each(n_targets):
    from agents.experiments.evaluation import play_episode
    from agents.registry import make_agent
    from bot_env.envs.bot_env import BOTEnv

    env = BOTEnv(scenario=_targets_scenario(n_targets))
    _, record = play_episode(env, make_agent("no_control", env, 0), 0)
    drawn = draw_episode(record, env.world)
    assert len(drawn.tl_panels) == n_targets and drawn.cs_panels == ()
    for ax, tgt in zip(drawn.tl_panels, record.scenario.targets, strict=True):
        assert tgt.name in ax.get_title() and _lines(ax, "carrier-range-depth")
    # two columns; the range label only under a panel with none below it
    labelled = [ax for ax in drawn.tl_panels if ax.get_xlabel()]
    assert len(labelled) == 2
    bottoms = {ax.get_subplotspec().colspan.start: ax for ax in labelled}
    assert set(bottoms) == {0, 1}
    for ax in drawn.tl_panels:
        below = [
            b
            for b in drawn.tl_panels
            if b.get_subplotspec().colspan.start == ax.get_subplotspec().colspan.start
            and b.get_subplotspec().rowspan.start > ax.get_subplotspec().rowspan.start
        ]
        assert bool(ax.get_xlabel()) == (not below)
    assert len(_lines(drawn.top_view, "target-track")) == n_targets
    _close(drawn)


def test_png_bytes_are_the_same_from_two_renders(s3, tmp_path):
    """Two renders of one episode are the same PNG, byte for byte (Agg, fixed metadata)."""
    from bot_env.render.episode import save_episode_png

    record, world = s3
    a = save_episode_png(record, tmp_path / "a.png", world, dpi=50, label="no_control")
    b = save_episode_png(record, tmp_path / "b.png", world, dpi=50, label="no_control")
    assert a.read_bytes() == b.read_bytes()


def test_every_draw_puts_the_panels_at_the_same_positions(s3):
    """Constrained layout's solver differs in the last bits from draw to draw (4e-16 of the
    figure, enough to change anti-aliased pixels): the figure's layout rounds it away."""
    record, world = s3
    positions = set()
    for _ in range(8):
        drawn = draw_episode(record, world)
        drawn.figure.draw_without_rendering()
        boxes = [ax.get_position().get_points() for ax in drawn.figure.axes]
        positions.add(np.array(boxes).tobytes())
        _close(drawn)
    assert len(positions) == 1
