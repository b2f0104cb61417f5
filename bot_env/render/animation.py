"""Episode animations: one :func:`~bot_env.render.episode.draw_episode` frame per recorded time.

The paper shows scenarios 3-4 as videos because the carrier's own propagation diagram (carrier
as source) changes whenever its depth does. :func:`episode_frames` draws an episode's record
one time at a time (the prefix that runs inside ``reset`` included) and :func:`save_gif`
writes the frames as a small looping GIF.

Cost: a frame takes about 0.3-0.4 s to draw at the default size. The carrier-as-source diagram
needs the field of a source at the carrier's depth; with reciprocity (range-independent
oceans) the env itself only holds the carrier-frequency fields at the *target* depths, so every
other depth the carrier visits costs one PyRAM run (about 1 s at 100 Hz on the default grid)
the first time, then comes from the disk cache.

Matplotlib, Pillow and imageio are imported lazily (inside the functions).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from bot_env.validation import as_float, as_int, fail

if TYPE_CHECKING:
    from bot_env.record import EpisodeRecord
    from bot_env.world import World

DEFAULT_FIGSIZE = (10.0, 4.0)  # inches; at DEFAULT_DPI a 720 x 288 px frame
DEFAULT_DPI = 72.0  # dots per inch: 10 pt text is 10 px high, the smallest easily read
DEFAULT_COLORS = 64  # GIF palette size (one more index is kept free for transparency)
PALETTE_MISS = 40.0  # RGB distance beyond which a frequent colour gets its own palette entry
PALETTE_MIN_SHARE = 5e-5  # ... if it covers at least this share of the sampled pixels
# colours of draw_episode's tracks and markers (carrier, target, TMA, range-depth history):
# each gets its own palette entry, so that small palettes do not merge the thin lines into grey
PALETTE_KEEP = ("tab:blue", "tab:green", "black", "white")
MAX_FPS = 50.0  # GIF delays are in 1/100 s; viewers slow down delays below 20 ms


# ---------------------------------------------------------------- validation
def check_every(every: Any) -> int:
    """``every`` as an int >= 1, or :class:`~bot_env.validation.ConfigError`."""
    return as_int(every, "every", ge=1)


def check_colors(colors: Any) -> int:
    """``colors`` (GIF palette size) as an int in [2, 255], or ``ConfigError``."""
    return as_int(colors, "colors", ge=2, le=255)


def check_fps(fps: Any) -> float:
    """``fps`` (frames per second) as a float in ``(0, MAX_FPS]``, or ``ConfigError``."""
    return as_float(fps, "fps", gt=0.0, le=MAX_FPS, unit="frames per second")


def check_gif_path(path: Any) -> Path:
    """``path`` as a :class:`~pathlib.Path` ending in ``.gif``, or ``ConfigError``."""
    if not isinstance(path, (str, Path)) or Path(path).suffix.lower() != ".gif":
        raise fail("path", str(path), "a file name ending in .gif")
    return Path(path)


def frame_times(n_times: int, every: int = 1) -> list[int]:
    """Indices of the recorded times drawn: ``0, every, 2 every, ...`` and always the last.

    Parameters
    ----------
    n_times : int
        Number of recorded times (``record.n_times``).
    every : int
        Draw every ``every``-th time.

    Returns
    -------
    list of int
        Increasing indices in ``[0, n_times - 1]``, ending with ``n_times - 1``.
    """
    every = check_every(every)
    n_times = as_int(n_times, "n_times", ge=1)
    idx = list(range(0, n_times, every))
    if idx[-1] != n_times - 1:
        idx.append(n_times - 1)
    return idx


# ---------------------------------------------------------------- frames
def episode_frames(
    record: EpisodeRecord,
    world: World | None = None,
    *,
    every: int = 1,
    dpi: float = DEFAULT_DPI,
    figsize: tuple[float, float] = DEFAULT_FIGSIZE,
    fixed_view: bool = True,
) -> list[np.ndarray]:
    """Draw a recorded episode, one frame per recorded time.

    Frame ``i`` is ``draw_episode(record, world, upto=t_i + 1)``: the top view (tracks so far,
    the TMA 2-sigma ellipse at time ``t_i``), the target-as-source diagram with the carrier's
    (range, depth) history, and the carrier-as-source diagram at the carrier's depth at time
    ``t_i`` with the target marked.

    Parameters
    ----------
    record : EpisodeRecord
        The episode (every recorded time, the prefix of scenarios 3-4 included).
    world : World, optional
        The world of its scenario (TL fields); built from ``record.scenario`` when None.
    every : int
        Draw every ``every``-th recorded time (the last one is always drawn).
    dpi : float
        Pixels per inch of the frames.
    figsize : (float, float)
        Figure (width, height) in inches; a frame is ``round(height * dpi)`` x
        ``round(width * dpi)`` pixels.
    fixed_view : bool
        Keep the top view's limits those of the whole episode (the last frame's), so that the
        picture does not jump from frame to frame (and the GIF's frame deltas stay small).

    Returns
    -------
    list of np.ndarray
        ``len(frame_times(record.n_times, every))`` RGB frames, each (H, W, 3) uint8.

    Raises
    ------
    ConfigError
        If ``every`` or ``dpi`` is out of range or ``record`` is not an EpisodeRecord.
    """
    from bot_env.render.episode import check_record, draw_episode, figure_to_rgb
    from bot_env.world import World

    record = check_record(record)
    world = World(record.scenario) if world is None else world
    dpi = as_float(dpi, "dpi", gt=0.0, le=600.0, unit="dots per inch")
    times = frame_times(record.n_times, every)
    # fields of the carrier-as-source diagrams: PyRAM for depths never seen before
    depths = {float(record.carrier[t, 2]) for t in times}
    world.carrier_loss_model.prefetch(depths)

    # the last time first: with fixed_view, its top-view limits are every frame's
    limits = None
    frames: dict[int, np.ndarray] = {}
    for t in [times[-1], *times[:-1]]:
        drawn = draw_episode(record, world, upto=t + 1, figsize=figsize)
        fig = drawn.figure
        fig.set_dpi(dpi)
        if fixed_view:
            ax = drawn.top_view
            if limits is None:
                fig.canvas.draw()  # settles the limits (equal aspect, adjusted data limits)
                limits = (ax.get_xlim(), ax.get_ylim())
            ax.set_xlim(*limits[0])
            ax.set_ylim(*limits[1])
            ax.set_aspect("equal", adjustable="box")
        frames[t] = figure_to_rgb(fig)
    return [frames[t] for t in times]


# ---------------------------------------------------------------- GIF
def _check_frames(frames: Any) -> list[np.ndarray]:
    allowed = "a non-empty list of RGB frames, arrays of shape (H, W, 3) and dtype uint8"
    if isinstance(frames, np.ndarray):
        frames = list(frames) if frames.ndim == 4 else [frames]
    if not isinstance(frames, Sequence) or len(frames) == 0:
        shown = f"{len(frames)} frames" if isinstance(frames, Sequence) else frames
        raise fail("frames", shown, allowed)
    out = []
    for i, frame in enumerate(frames):
        if not isinstance(frame, np.ndarray) or frame.ndim != 3 or frame.shape[2] != 3:
            shape = getattr(frame, "shape", type(frame).__name__)
            raise fail(f"frames[{i}]", shape, allowed)
        if frame.dtype != np.uint8:
            raise fail(f"frames[{i}].dtype", str(frame.dtype), allowed)
        if frame.shape != frames[0].shape:
            raise fail(
                f"frames[{i}].shape",
                frame.shape,
                f"{frames[0].shape}, the shape of frames[0] (all frames must have one size)",
            )
        out.append(frame)
    return out


def _palette(sample: np.ndarray, colors: int) -> np.ndarray:
    """An RGB palette (colors, 3) for the pixels of ``sample`` (N, 3), uint8.

    Median cut on three quarters of the colours; the rest go first to the line colours of
    ``PALETTE_KEEP`` that occur in the sample, then, most frequent first, to colours the median
    cut misses by more than ``PALETTE_MISS`` (RGB distance) and that cover at least
    ``PALETTE_MIN_SHARE`` of the sample: median cut spends its colours on the large
    colour-mapped diagrams and would merge the thin lines of the top view (carrier blue,
    target green) into one grey.
    """
    from matplotlib.colors import to_rgb
    from PIL import Image

    n_cut = max(2, colors - colors // 4)
    img = Image.fromarray(sample[None, :, :])
    cut = img.quantize(colors=n_cut, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    pal = np.array((cut.getpalette() or [])[: 3 * n_cut], dtype=np.int64).reshape(-1, 3)
    uniq, counts = np.unique(_pack(sample), return_counts=True)
    keep = counts >= PALETTE_MIN_SHARE * len(sample)
    order = np.argsort(-counts[keep], kind="stable")
    rgb = _unpack(uniq[keep][order])
    miss = np.linalg.norm(rgb - pal[_nearest(rgb, pal)], axis=1)
    present = set(uniq.tolist())
    extra: list[np.ndarray] = []
    for name in PALETTE_KEEP:
        c = np.round(255 * np.array(to_rgb(name))).astype(np.int64)
        if len(pal) + len(extra) < colors and int(_pack(c[None])[0]) in present:
            if not (pal == c).all(axis=1).any():
                extra.append(c)
    for c, d in zip(rgb, miss, strict=True):
        if len(pal) + len(extra) >= colors:
            break
        if d > PALETTE_MISS and all(np.linalg.norm(c - e) > PALETTE_MISS for e in extra):
            extra.append(c)
    if extra:
        pal = np.concatenate([pal, np.array(extra)])
    return pal.astype(np.uint8)


def quantize_frames(frames: Sequence[np.ndarray], colors: int = DEFAULT_COLORS) -> np.ndarray:
    """Map every frame to one shared adaptive palette (no dithering).

    A shared palette keeps the pixels that do not change between frames identical, so the GIF
    stores only what changed; no dithering keeps flat regions flat (LZW compresses them well).
    The palette is a median cut of a sample of the frames, completed by the frequent colours
    it misses (see ``_palette``).

    Parameters
    ----------
    frames : sequence of np.ndarray, each (H, W, 3) uint8
        The frames.
    colors : int
        Palette size, in [2, 255].

    Returns
    -------
    np.ndarray, shape (n, H, W, 3), uint8
        The frames with at most ``colors`` distinct colours in all.
    """
    frames = _check_frames(frames)
    colors = check_colors(colors)
    # palette from every pixel of up to 8 frames spread over the episode, first and last in
    pick = np.unique(np.linspace(0, len(frames) - 1, min(len(frames), 8)).round().astype(int))
    sample = np.concatenate([frames[i].reshape(-1, 3) for i in pick])
    pal = _palette(sample, colors)
    out = np.empty((len(frames), *frames[0].shape), dtype=np.uint8)
    for i, frame in enumerate(frames):
        # exact nearest palette colour (Pillow's own lookup is approximate for big palettes)
        uniq, inverse = np.unique(_pack(frame.reshape(-1, 3)), return_inverse=True)
        out[i] = pal[_nearest(_unpack(uniq), pal)[inverse.ravel()]].reshape(frame.shape)
    return out


def _pack(rgb: np.ndarray) -> np.ndarray:
    """(N, 3) uint8 colours as (N,) int64 ``0xRRGGBB``."""
    c = rgb.astype(np.int64)
    return (c[:, 0] << 16) | (c[:, 1] << 8) | c[:, 2]


def _unpack(packed: np.ndarray) -> np.ndarray:
    """Inverse of :func:`_pack`: (N,) int64 to (N, 3) int64."""
    return np.stack([(packed >> 16) & 255, (packed >> 8) & 255, packed & 255], axis=1)


def _nearest(rgb: np.ndarray, pal: np.ndarray, chunk: int = 4096) -> np.ndarray:
    """Index of the nearest (Euclidean RGB) palette colour of each colour, (N,) intp."""
    p = pal.astype(np.int64)
    out = np.empty(len(rgb), dtype=np.intp)
    for a in range(0, len(rgb), chunk):
        d = ((rgb[a : a + chunk, None, :].astype(np.int64) - p[None, :, :]) ** 2).sum(axis=2)
        out[a : a + chunk] = np.argmin(d, axis=1)
    return out


def save_gif(
    frames: Sequence[np.ndarray],
    path: str | Path,
    fps: float = 4,
    *,
    colors: int = DEFAULT_COLORS,
    loop: int = 0,
) -> Path:
    """Write frames as an animated GIF (imageio v3, Pillow plugin); returns the path.

    Frames are mapped to one shared palette of ``colors`` colours (:func:`quantize_frames`)
    and written with Pillow's frame-delta optimisation (unchanged pixels are transparent).
    Pillow merges consecutive identical frames into one (their delays add up), so the file
    may hold fewer frames than given if some are repeated (never the case for
    :func:`episode_frames`, whose titles show the time).

    Parameters
    ----------
    frames : sequence of np.ndarray, each (H, W, 3) uint8
        RGB frames, all of one shape.
    path : str or Path
        Output file; must end in ``.gif``. Its folder is created if needed.
    fps : float
        Frames per second, in ``(0, 50]``; each frame is shown ``1000 / fps`` ms.
    colors : int
        Palette size, in [2, 255].
    loop : int
        Number of loops; 0 loops forever.

    Returns
    -------
    Path

    Raises
    ------
    ConfigError
        For an empty frame list, frames that are not (H, W, 3) uint8 or not all of one shape,
        ``fps`` <= 0 (or > 50), or a path not ending in ``.gif``.
    """
    import imageio.v3 as iio

    frames = _check_frames(frames)
    fps = check_fps(fps)
    path = check_gif_path(path)
    loop = as_int(loop, "loop", ge=0)
    data = quantize_frames(frames, colors)
    path.parent.mkdir(parents=True, exist_ok=True)
    iio.imwrite(
        path,
        data,
        plugin="pillow",
        is_batch=True,
        loop=loop,
        duration=1000.0 / fps,
        optimize=True,
    )
    return path
