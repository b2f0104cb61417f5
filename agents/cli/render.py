"""``bot render``: one episode of an agent (or a saved record) as an animated GIF."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from agents.cli.common import SubParsers
from bot_env.registration import ALL_SCENARIO_IDS, check_env_id
from bot_env.validation import fail

if TYPE_CHECKING:
    from bot_env.record import EpisodeRecord


def add_parser(sub: SubParsers) -> None:
    """Register ``bot render``."""
    p = sub.add_parser(
        "render",
        help="draw one episode of an agent as an animated GIF",
        description="Run one episode of an agent (or read a saved record) and write it as a "
        "looping GIF, one frame per recorded time (prefix included): top view with the TMA "
        "2-sigma ellipse, the target-as-source diagram with the carrier's (range, depth) "
        "history and the carrier-as-source diagram at the carrier's present depth.",
    )
    p.add_argument("--env", metavar="ID", help=f"one of {sorted(ALL_SCENARIO_IDS)}")
    p.add_argument(
        "--agent",
        default="mdp",
        metavar="NAME",
        help="agent name (as in `bot eval`) or ALGO:PATH of a trained RL model (default: mdp)",
    )
    p.add_argument("--seed", type=int, default=0, help="episode seed (default: 0)")
    p.add_argument(
        "--record", type=Path, default=None, help="draw this saved record (.npz) instead"
    )
    p.add_argument(
        "--save-record", type=Path, default=None, help="also save the episode's record (.npz)"
    )
    p.add_argument(
        "--out", type=Path, default=Path("episode.gif"), help="GIF to write (default: %(default)s)"
    )
    p.add_argument("--fps", type=float, default=4.0, help="frames per second (default: 4)")
    p.add_argument(
        "--every", type=int, default=1, help="draw every N-th recorded time (default: 1)"
    )
    p.add_argument(
        "--colors",
        type=int,
        default=None,
        help="GIF palette size, 2-255 (default: 64; `bot compare` reports use 32)",
    )
    p.add_argument(
        "--no-progress",
        action="store_true",
        help="no progress: neither the stage lines on stderr nor the bars (on a terminal) over "
        "the TL fields to compute, the episode's steps and the frames",
    )
    p.set_defaults(func=run)


def _stage(progress: bool | None, text: str) -> None:
    """Say on stderr which stage of the rendering starts (not when ``progress`` is False).

    The stages are long (scenario 3 on a busy machine: about 1 min of episode, 3 min of
    frames, 15 s of GIF); a terminal shows a bar over each of the first two as well.
    """
    if progress is not False:
        print(f"bot render: {text}", file=sys.stderr, flush=True)


def _check_agent_name(name: str) -> None:
    """An RL model given as ``ALGO:PATH`` must exist (checked before running anything)."""
    if ":" in name:
        path = Path(name.split(":", 1)[1])
        if not path.is_file():
            raise fail("agent", name, "ALGO:PATH with PATH an existing model file (.zip)")


def check_gif_out(out: Any) -> Path:
    """``out`` ends in ``.gif`` and can be written (its folder created); nothing is created."""
    from agents.experiments.outputs import check_out_file
    from bot_env.render.animation import check_gif_path

    return check_out_file(check_gif_path(out), [".gif"], "out")


def render_record_gif(
    record: Any,
    out: Path,
    fps: float = 4,
    every: int = 1,
    colors: int | None = None,
    progress: bool | None = None,
    label: str | None = None,
) -> dict[str, Any]:
    """Write a recorded episode as a GIF; returns ``path``, ``frames``, ``kb``, ``mean_cost``.

    ``progress``: a line on stderr as each stage starts (drawing the frames, writing the GIF)
    and bars over the TL fields to compute and the frames (True; None: the bars on a terminal
    only; False: nothing); ``label``: the agent's name in the legends (None: "carrier").
    """
    from bot_env.render.animation import (
        DEFAULT_COLORS,
        check_colors,
        check_every,
        check_fps,
        episode_frames,
        save_gif,
    )
    from bot_env.render.checks import check_record

    record = check_record(record)
    out = check_gif_out(out)
    fps = check_fps(fps)
    every = check_every(every)
    colors = check_colors(DEFAULT_COLORS if colors is None else colors)
    from bot_env.world import World

    world = World(record.scenario, progress=progress)
    n_frames = len(range(0, record.n_times, every)) + ((record.n_times - 1) % every != 0)
    _stage(progress, f"drawing {n_frames} frames (every {every} of {record.n_times} times)")
    frames = episode_frames(record, world, every=every, progress=progress, label=label)
    _stage(progress, f"writing {out} ({len(frames)} frames, {colors} colours)")
    path = save_gif(frames, out, fps=fps, colors=colors)
    return {
        "path": path,
        "frames": len(frames),
        "kb": path.stat().st_size / 1024.0,
        "mean_cost": float(record.controlled_costs().mean()),
    }


def render_episode_gif(
    env_id: str,
    agent_name: str,
    seed: int,
    out: Path,
    fps: float = 4,
    every: int = 1,
    colors: int | None = None,
    save_record: Path | None = None,
    progress: bool | None = None,
) -> dict[str, Any]:
    """Run one episode of ``agent_name`` on ``env_id`` and write it as a GIF.

    Parameters
    ----------
    env_id : str
        One of ``bot_env.registration.ALL_SCENARIO_IDS``.
    agent_name : str
        Any spec of :func:`agents.registry.make_agent` (``ALGO:PATH`` included).
    seed : int
        Seed of the episode and of the agent.
    out : Path
        GIF to write (``.gif``).
    fps, every, colors
        Frames per second in (0, 50], every ``every``-th recorded time drawn (and the last),
        palette size in [2, 255] (default ``bot_env.render.animation.DEFAULT_COLORS``).
    save_record : Path, optional
        Also save the episode's record there (``.npz``).
    progress : bool or None
        A line on stderr as each stage starts (the episode, the frames, the GIF) and bars over
        the TL fields, the episode's steps and the frames (True; None: the bars on a terminal
        only; False: nothing).

    Returns
    -------
    dict
        As :func:`render_record_gif`: ``path``, ``frames``, ``kb`` (KiB) and ``mean_cost`` (dB).

    Raises
    ------
    ConfigError
        For a bad option or an output that cannot be written, checked before the episode runs.
    """
    seed = _check_episode_options(env_id, agent_name, seed, out, fps, every, colors, save_record)
    record = _play_one(env_id, agent_name, seed, progress)
    if save_record is not None:
        record.save(save_record)
    return render_record_gif(record, out, fps, every, colors, progress, agent_name)


def _check_episode_options(
    env_id: str,
    agent_name: str,
    seed: int,
    out: Path,
    fps: float,
    every: int,
    colors: int | None,
    save_record: Path | None,
) -> int:
    """:func:`render_episode_gif`'s options checked before the episode runs; returns the seed."""
    from agents.experiments.outputs import check_out_file
    from bot_env.render.animation import check_colors, check_every, check_fps
    from bot_env.validation import as_int

    check_env_id(env_id)
    seed = as_int(seed, "seed", ge=0)
    check_gif_out(out)
    check_fps(fps)
    check_every(every)
    if colors is not None:
        check_colors(colors)
    if save_record is not None:
        if Path(save_record).suffix != ".npz":
            raise fail("save_record", str(save_record), "a file name ending in .npz")
        check_out_file(save_record, [".npz"], "save_record")
    _check_agent_name(agent_name)
    return seed


def _play_one(env_id: str, agent_name: str, seed: int, progress: bool | None) -> EpisodeRecord:
    """The record of one episode of ``agent_name`` on ``env_id`` from ``seed``."""
    import gymnasium as gym

    from agents.experiments.evaluation import play_episode
    from agents.registry import make_agent

    env = gym.make(env_id)  # its World says which TL fields it computes, if any
    try:
        steps = int(env.unwrapped.scenario.horizon_steps)  # type: ignore[attr-defined]
        _stage(progress, f"playing {agent_name} on {env_id}, seed {seed} ({steps} steps)")
        _, record = play_episode(
            env, make_agent(agent_name, env, seed), seed, env_id, progress=progress
        )
    finally:
        env.close()
    return record


def run(args: argparse.Namespace) -> int:
    """Render and print what was written."""
    t0 = time.perf_counter()
    check_gif_out(args.out)  # before anything is read or run
    if args.record is not None:
        from bot_env.record import EpisodeRecord

        info = render_record_gif(
            EpisodeRecord.load(args.record),
            args.out,
            args.fps,
            args.every,
            args.colors,
            progress=False if args.no_progress else None,
        )
        what = f"record {args.record}"
    else:
        if args.env is None:
            raise fail("env", None, f"one of {sorted(ALL_SCENARIO_IDS)} (or --record FILE.npz)")
        info = render_episode_gif(
            args.env,
            args.agent,
            args.seed,
            args.out,
            args.fps,
            args.every,
            args.colors,
            args.save_record,
            progress=False if args.no_progress else None,
        )
        what = f"{args.agent} on {args.env} seed {args.seed}"
    elapsed = time.perf_counter() - t0
    print(
        f"wrote {info['path']}: {info['frames']} frames, {info['kb']:.0f} KB; "
        f"{what}: mean cost {info['mean_cost']:.2f} dB ({elapsed:.0f} s)"
    )
    return 0
