"""Episode animations: frames per recorded time, the GIF writer and ``bot render``."""

from __future__ import annotations

import argparse
import itertools

import gymnasium as gym
import numpy as np
import pytest

import bot_env  # noqa: F401  (registers the envs)
from bot_env.render.animation import DEFAULT_COLORS, episode_frames, save_gif
from bot_env.validation import ConfigError

ENV_ID = "bot_env/Scenario1-v0"  # no prefix, 40 controlled steps: 41 recorded times
N_TIMES = 41
EVERY = 15  # times 0, 15, 30 and the last one, 40
N_FRAMES = 4
DPI = 40.0
FIGSIZE = (8.0, 3.5)  # inches: 320 x 140 pixels at 40 dpi
SHAPE = (140, 320, 3)


def _run(agent_name: str = "no_control", seed: int = 0, steps: int | None = None):
    """The record of an episode (or of its first ``steps`` steps) of the agent."""
    from agents.registry import make_agent
    from bot_env.envs.decision_view import decision_view

    env = gym.make(ENV_ID)
    agent = make_agent(agent_name, env, seed)
    obs, info = env.reset(seed=seed)
    agent.end_episode()
    done, n = False, 0
    while not done and (steps is None or n < steps):
        obs, _, term, trunc, info = env.step(agent.decide(obs, decision_view(info)))
        done, n = term or trunc, n + 1
    return env.unwrapped.privileged().episode_record()


def _frames(record, **kwargs):
    return episode_frames(record, every=EVERY, dpi=DPI, figsize=FIGSIZE, **kwargs)


@pytest.fixture(scope="module")
def episode():
    return _run()


@pytest.fixture(scope="module")
def frames(episode):
    return _frames(episode)


def test_one_frame_per_selected_time_with_the_last(episode, frames):
    assert episode.n_times == N_TIMES
    assert len(frames) == N_FRAMES
    for f in frames:
        assert f.shape == SHAPE and f.dtype == np.uint8


def test_frames_change_as_the_carrier_moves(frames):
    for a, b in itertools.pairwise(frames):
        changed = np.any(a != b, axis=2)
        assert changed.sum() > 200  # tracks, markers and title, not one pixel of noise


def test_frame_shows_time_n_not_the_last_time():
    # the frame of time 15 drawn from the whole episode (on the whole episode's axes) is
    # draw_episode(whole, upto=16); drawn without the fixed view it is the last frame of an
    # env stopped at time 15 (same seed and actions, so the same first 16 records)
    from bot_env.render.episode import draw_episode, figure_to_rgb

    whole = _run("greedy")
    short = _run("greedy", steps=15)
    assert short.n_times == 16
    depths = whole.carrier[:, 2]
    assert depths[15] != depths[-1]
    fixed = _frames(whole)
    fig = draw_episode(whole, upto=16, figsize=FIGSIZE).figure
    fig.set_dpi(DPI)
    assert np.array_equal(figure_to_rgb(fig), fixed[1])  # times 0, 15, 30, 40
    part = _frames(short, fixed_view=False)
    assert len(part) == 2  # times 0 and 15
    fig = draw_episode(short, figsize=FIGSIZE).figure
    fig.set_dpi(DPI)
    assert np.array_equal(figure_to_rgb(fig), part[1])
    assert not np.array_equal(fixed[1], fixed[-1])


def test_frames_keep_the_whole_episodes_axes():
    """With the fixed view only what was drawn changes between frames, not the axes."""
    from bot_env.render.episode import draw_episode

    record = _run("greedy")
    first, last = draw_episode(record, upto=1), draw_episode(record)
    for a, b in zip(first.figure.axes, last.figure.axes, strict=True):
        assert a.get_xlim() == b.get_xlim() and a.get_ylim() == b.get_ylim()


def test_frames_with_a_reference(episode):
    """The reference (here the same episode's costs) is drawn in every frame."""
    plain = _frames(episode)
    with_ref = _frames(episode, reference=episode.cost + 3.0, reference_label="shifted")
    assert len(with_ref) == len(plain)
    assert any(not np.array_equal(a, b) for a, b in zip(plain, with_ref, strict=True))
    with pytest.raises(ConfigError, match="reference: got"):
        _frames(episode, reference=np.zeros(3))


def test_gif_decodes_to_the_frames(frames, tmp_path):
    import imageio.v3 as iio

    path = save_gif(frames, tmp_path / "sub" / "ep.gif", fps=4)
    assert path.is_file() and path.read_bytes()[:6] == b"GIF89a"
    decoded = iio.imread(path, index=None)
    assert decoded.shape == (N_FRAMES, *SHAPE)
    # palette quantization only: close to the input frames, each frame its own picture
    err = np.abs(decoded.astype(int) - np.stack(frames).astype(int))
    assert err.mean() < 4.0
    for i in range(N_FRAMES - 1):
        assert not np.array_equal(decoded[i], decoded[i + 1])
    meta = iio.immeta(path)
    assert meta["duration"] == 250 and meta["loop"] == 0


def test_same_seed_same_frames_and_bytes(frames, tmp_path):
    again = _frames(_run())
    assert len(again) == len(frames)
    for a, b in zip(frames, again, strict=True):
        assert np.array_equal(a, b)
    p1 = save_gif(frames, tmp_path / "a.gif")
    p2 = save_gif(again, tmp_path / "b.gif")
    assert p1.read_bytes() == p2.read_bytes()


def test_bad_inputs_raise_config_error(episode, frames, tmp_path):
    from bot_env.render.episode import draw_episode

    gif = tmp_path / "x.gif"
    f0 = frames[0]
    with pytest.raises(ConfigError, match="frames: got '0 frames'"):
        save_gif([], gif)
    with pytest.raises(ConfigError, match=r"frames\[1\]\.shape: got \(140, 319, 3\)"):
        save_gif([f0, f0[:, :-1]], gif)
    with pytest.raises(ConfigError, match=r"frames\[0\]\.dtype"):
        save_gif([f0.astype(float)], gif)
    with pytest.raises(ConfigError, match=r"frames\[0\]: got \(140, 320\)"):
        save_gif([f0[..., 0]], gif)
    for fps in (0, -1, float("nan")):
        with pytest.raises(ConfigError, match="fps: got"):
            save_gif([f0], gif, fps=fps)
    with pytest.raises(ConfigError, match=r"path: got .*x\.png'; allowed: .*\.gif"):
        save_gif([f0], tmp_path / "x.png")
    assert not any(tmp_path.iterdir())  # nothing written on bad input
    with pytest.raises(ConfigError, match="every: got 0"):
        episode_frames(episode, every=0)
    with pytest.raises(ConfigError, match="dpi: got"):
        episode_frames(episode, dpi=0)
    with pytest.raises(ConfigError, match="record: got 'OrderEnforcing'"):
        episode_frames(gym.make(ENV_ID))  # an env, not a record
    for upto in (0, N_TIMES + 1):
        with pytest.raises(ConfigError, match=f"upto: got {upto}"):
            draw_episode(episode, upto=upto)


# ---------------------------------------------------------------- bot render
def _cli(argv: list[str]) -> tuple[int, argparse.Namespace]:
    """Like ``agents.cli.main`` for the render subcommand only."""
    from agents.cli.render import add_parser as add_render_parser

    parser = argparse.ArgumentParser(prog="bot")
    sub = parser.add_subparsers(dest="command", required=True)
    add_render_parser(sub)
    args = parser.parse_args(argv)
    try:
        return int(args.func(args)), args
    except ConfigError as err:
        print(f"bot {args.command}: error: {err}")
        return 2, args


def test_render_defaults():
    from pathlib import Path

    from agents.cli.render import add_parser as add_render_parser

    parser = argparse.ArgumentParser(prog="bot")
    add_render_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["render", "--env", ENV_ID])
    assert (args.agent, args.seed, args.out, args.fps, args.every) == (
        "mdp",
        0,
        Path("episode.gif"),
        4,
        1,
    )
    assert _cli(["render"])[0] == 2  # neither --env nor --record


def test_render_cli_writes_the_gif(tmp_path, capsys):
    import imageio.v3 as iio
    from helpers import episode_cost

    from agents.registry import make_agent

    out = tmp_path / "cli.gif"
    argv = ["render", "--env", ENV_ID, "--agent", "no_control", "--every", "20"]
    code, _ = _cli([*argv, "--seed", "1", "--out", str(out), "--fps", "5"])
    assert code == 0
    printed = capsys.readouterr().out
    decoded = iio.imread(out, index=None)
    assert decoded.shape[0] == 3  # times 0, 20, 40
    assert iio.immeta(out)["duration"] == 200
    kb = out.stat().st_size / 1024
    assert str(out) in printed and "3 frames" in printed and f"{kb:.0f} KB" in printed
    env = gym.make(ENV_ID)
    expected = episode_cost(env, make_agent("no_control", env, 1), 1)
    assert f"mean cost {expected:.2f} dB" in printed


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--env", "bot_env/Scenario9-v0"], "env: got 'bot_env/Scenario9-v0'"),
        (["--agent", "genius"], "agent: got 'genius'"),
        (["--agent", "ppo:/nonexistent/model.zip"], "agent: got 'ppo:/nonexistent"),
        (["--out", "episode.mp4"], "path: got 'episode.mp4'"),
        (["--fps", "0"], "fps: got 0.0"),
        (["--every", "0"], "every: got 0"),
        (["--colors", "1"], "colors: got 1"),
        (["--colors", "256"], "colors: got 256"),
        (["--seed", "-1"], "seed: got -1"),
    ],
)
def test_render_cli_bad_input_exits_2(extra, message, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = ["render", "--env", ENV_ID, "--agent", "no_control", *extra]
    code, _ = _cli(argv)
    assert code == 2
    printed = capsys.readouterr().out
    assert printed.startswith("bot render: error: ") and message in printed
    assert not any(tmp_path.iterdir())


def test_a_saved_record_draws_the_same_gif(tmp_path, capsys):
    """An episode drawn from its saved record (no episode run) gives the same GIF bytes."""
    from agents.cli.render import render_record_gif
    from bot_env.record import EpisodeRecord

    saved = tmp_path / "ep.npz"
    argv = ["render", "--env", ENV_ID, "--agent", "greedy", "--every", "20"]
    assert _cli([*argv, "--out", str(tmp_path / "a.gif"), "--save-record", str(saved)])[0] == 0
    render_record_gif(EpisodeRecord.load(saved), tmp_path / "b.gif", every=20, label="greedy")
    assert (tmp_path / "a.gif").read_bytes() == (tmp_path / "b.gif").read_bytes()
    # the record alone (the agent's name unknown: "carrier" in the legends)
    c = tmp_path / "c.gif"
    assert _cli(["render", "--record", str(saved), "--every", "20", "--out", str(c)])[0] == 0
    assert c.is_file() and f"record {saved}" in capsys.readouterr().out


def test_bot_render_names_the_agent(tmp_path, monkeypatch):
    """Every frame's legends carry the agent's name, not "carrier (episode)"."""
    import bot_env.render.episode as episode
    from agents.cli.render import render_episode_gif

    seen: list[list[str]] = []
    original = episode.draw_episode

    def wrapped(*args, **kwargs):
        drawn = original(*args, **kwargs)
        for ax in (drawn.top_view, drawn.cost_panel):
            seen.append([t.get_text() for t in ax.get_legend().get_texts()])
        return drawn

    monkeypatch.setattr(episode, "draw_episode", wrapped)
    render_episode_gif(ENV_ID, "greedy", 0, tmp_path / "g.gif", every=40)
    assert len(seen) == 4  # two frames, two legends each
    assert all("carrier (greedy)" in texts for texts in seen[0::2])
    assert all("greedy ($C^W$)" in texts for texts in seen[1::2])
    assert not any("episode" in t for texts in seen for t in texts)


def test_the_gif_is_legible_by_default():
    """The animation's default frame: the episode figure's layout, its smallest text >= 9 px."""
    from bot_env.render import animation, episode

    assert animation.DEFAULT_FIGSIZE == episode.DEFAULT_FIGSIZE
    width, height = (round(v * animation.DEFAULT_DPI) for v in animation.DEFAULT_FIGSIZE)
    assert width >= 1200 and height >= 500
    x_small_pt = 10.0 * 0.694  # matplotlib's "x-small" at the default 10 pt font
    assert x_small_pt * animation.DEFAULT_DPI / 72.0 >= 9.0


def test_render_episode_gif_returns_its_numbers(tmp_path):
    from agents.cli.render import render_episode_gif

    info = render_episode_gif(ENV_ID, "greedy", 0, tmp_path / "g.gif", every=40)
    assert set(info) == {"path", "frames", "kb", "mean_cost"}
    assert info["frames"] == 2  # times 0 and 40
    assert info["kb"] == pytest.approx(info["path"].stat().st_size / 1024)
    assert np.isfinite(info["mean_cost"])


@pytest.mark.parametrize("colors", [12, 32])
def test_small_palettes_keep_the_track_colours(frames, colors):
    """The carrier (tab:blue) and target (tab:green) lines keep their exact colours at small
    palette sizes, instead of being merged into the diagrams' colours."""
    from matplotlib.colors import to_rgb

    from bot_env.render.animation import quantize_frames

    out = quantize_frames(frames, colors)
    pixels = np.stack(frames).reshape(-1, 3)
    for name in ("tab:blue", "tab:green"):
        rgb = np.round(255 * np.array(to_rgb(name))).astype(np.uint8)
        where = (pixels == rgb).all(axis=1)
        assert where.any(), f"{name} is not drawn in the frames"  # the figure changed?
        assert (out.reshape(-1, 3)[where] == rgb).all(axis=1).all(), name
    assert len(np.unique(out.reshape(-1, 3), axis=0)) <= colors


def test_the_palette_keeps_rare_line_colours():
    """A few pixels of a kept colour survive a palette spent on a large colour ramp."""
    from bot_env.render.animation import quantize_frames

    ramp = np.linspace(0, 255, 400).astype(np.uint8)
    frame = np.stack(
        np.broadcast_arrays(ramp[None, :], ramp[:, None], 128 - ramp[None, :] // 2), -1
    )
    frame = np.ascontiguousarray(frame[:200])
    frame[10, 10:13] = (31, 119, 180)  # tab:blue, 3 of 80 000 pixels
    out = quantize_frames([frame], 8)[0]
    assert (out[10, 10:13] == (31, 119, 180)).all()


def _tl_like_frame() -> np.ndarray:
    """A frame like the episode figure's: white, a big TL field (mostly mid-scale greens and
    cyans, as in the fields of the shipped scenarios), a thin band of the loud reds, a colour
    bar with the whole ramp, and black text."""
    import matplotlib

    from bot_env.render.style import TL_CMAP

    cmap = matplotlib.colormaps[TL_CMAP]
    rng = np.random.default_rng(0)
    frame = np.full((300, 600, 3), 255, dtype=np.uint8)
    u = np.clip(rng.normal(0.45, 0.08, size=(260, 420)), 0.0, 1.0)  # the field's body
    u[:, :12] = np.linspace(0.0, 0.12, 12)[None, :]  # loud reds near the source
    frame[20:280, 20:440] = np.round(255 * cmap(u)[..., :3]).astype(np.uint8)
    bar = np.linspace(0.0, 1.0, 260)[:, None].repeat(16, axis=1)
    frame[20:280, 480:496] = np.round(255 * cmap(bar)[..., :3]).astype(np.uint8)
    frame[5:8, 100:300] = 0  # a line of text
    return frame


@pytest.fixture(scope="module")
def figure_frame(episode):
    """An episode figure at the animation's size, and the pixel box of its colour bar."""
    from bot_env.render.animation import DEFAULT_DPI, DEFAULT_FIGSIZE
    from bot_env.render.episode import draw_episode, figure_to_rgb

    drawn = draw_episode(episode, figsize=DEFAULT_FIGSIZE)
    drawn.figure.set_dpi(DEFAULT_DPI)
    drawn.figure.canvas.draw()
    box = drawn.colorbar.ax.get_window_extent().frozen()
    height = drawn.figure.canvas.get_width_height()[1]
    frame = figure_to_rgb(drawn.figure)
    rows = (height - int(box.y1) + 2, height - int(box.y0) - 2)  # image rows, top to bottom
    cols = (int(box.x0) + 2, int(box.x1) - 2)
    return frame, rows, cols


@pytest.mark.parametrize("colors", [DEFAULT_COLORS, 32])
def test_the_palette_keeps_the_colour_maps_red_end(figure_frame, colors):
    """The TL scale's loud reds stay red at the default palette size and at the report's 32
    colours (a plain median cut of the figure's pixels turns them orange: (255, 115, 0) for
    (255, 26, 0) at 32 colours)."""
    from bot_env.render.animation import quantize_frames

    frame, (top, bottom), (left, right) = figure_frame
    out = quantize_frames([frame], colors)[0]
    red_end = slice(bottom - (bottom - top) // 8, bottom)  # 40-50 dB: dark red to red
    src = frame[red_end, left:right].reshape(-1, 3).astype(int)
    got = out[red_end, left:right].reshape(-1, 3).astype(int)
    assert (src[:, 0] > 100).all() and (src[:, 2] < 30).all()  # the colour bar's red end
    assert (got[:, 1] < 45).all(), got[got[:, 1].argmax()]  # no orange
    assert (np.linalg.norm(got - src, axis=1) < 45).all()
    # the whole bar stays within half a ramp step of the drawn colours
    bar = out[top:bottom, left:right].astype(int) - frame[top:bottom, left:right].astype(int)
    assert np.linalg.norm(bar, axis=2).max() < 45


def test_the_palette_samples_a_ramp_it_has_few_pixels_of():
    """A colour bar beside a large field of mid-scale colours keeps its whole ramp."""
    from bot_env.render.animation import quantize_frames

    frame = _tl_like_frame()
    src = frame.astype(int)
    for colors in (DEFAULT_COLORS, 32):
        out = quantize_frames([frame], colors)[0].astype(int)
        bar = np.linalg.norm(out[20:280, 480:496] - src[20:280, 480:496], axis=2)
        assert bar.max() < 45, colors
        assert len(np.unique(out.reshape(-1, 3), axis=0)) <= colors


def test_ramp_samples_span_the_map_evenly():
    from bot_env.render.animation import ramp_samples

    s = ramp_samples("jet_r", 16)
    assert s.shape == (16, 3)
    steps = np.linalg.norm(np.diff(s, axis=0), axis=1)
    assert steps.max() < 1.5 * steps.mean()  # evenly along the ramp, not in its parameter
    np.testing.assert_array_equal(s[0], [128, 0, 0])  # jet_r starts dark red
    np.testing.assert_array_equal(s[-1], [0, 0, 128])  # and ends dark blue


def test_a_frame_without_the_colour_map_keeps_its_palette_for_its_own_colours():
    """No ramp samples are reserved when the frames do not show the colour map."""
    from bot_env.render.animation import quantize_frames

    frame = np.full((50, 80, 3), 255, dtype=np.uint8)
    frame[10:20, 10:70] = (31, 119, 180)  # tab:blue
    frame[30:40, 10:70] = (200, 200, 200)
    out = quantize_frames([frame], 8)[0]
    assert np.array_equal(out, frame)
