"""Episode animations: one :func:`~bot_env.render.episode.draw_episode` frame per recorded time.

:func:`episode_frames` draws a record one time at a time on the whole episode's axes (about
0.5-1 s a frame); :func:`save_gif` writes the frames as a looping GIF on one palette that keeps
what the figure means (:func:`_palette`). Matplotlib, Pillow and imageio are imported lazily.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from bot_env.render.style import FIGURE_COLORS, LINE_COLORS, TL_CMAP
from bot_env.validation import as_float, as_int, fail

if TYPE_CHECKING:
    from bot_env.record import EpisodeRecord
    from bot_env.world import World

#: inches: the episode figure's own size (its layout), at DEFAULT_DPI a 1248 x 518 px frame
DEFAULT_FIGSIZE = (13.0, 5.4)
#: dots per inch: the legends' x-small text (6.9 pt) is 9 px high, 10 pt text 13 px
DEFAULT_DPI = 96.0
DEFAULT_COLORS = 64  # GIF palette size (one more index is kept free for transparency)
PALETTE_MISS = 40.0  # RGB distance beyond which a frequent colour gets its own palette entry
PALETTE_MIN_SHARE = 5e-5  # ... if it covers at least this share of the sampled pixels
TINT_TOLERANCE = 30.0  # RGB distance: pixels within it of a line's half tint are that tint
PALETTE_RAMP_SHARE = 0.5  # the share of the palette that samples the TL colour map's ramp
PALETTE_RAMP_MAX = 48  # ... at most this many (the ramp is then within about 12 RGB units)
RAMP_TOLERANCE = 10.0  # RGB distance within which a pixel counts as one of the ramp's colours
RAMP_MIN_SHARE = 0.01  # the ramp is sampled if at least this share of the pixels is on it
MAX_FPS = 50.0  # GIF delays are in 1/100 s; viewers slow down delays below 20 ms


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


def _frame_times(n_times: int, every: int) -> list[int]:
    """Indices of the recorded times drawn: ``0, every, 2 every, ...`` and always the last."""
    every = check_every(every)
    n_times = as_int(n_times, "n_times", ge=1)
    idx = list(range(0, n_times, every))
    if idx[-1] != n_times - 1:
        idx.append(n_times - 1)
    return idx


def episode_frames(
    record: EpisodeRecord,
    world: World | None = None,
    *,
    every: int = 1,
    dpi: float = DEFAULT_DPI,
    figsize: tuple[float, float] = DEFAULT_FIGSIZE,
    fixed_view: bool = True,
    reference: EpisodeRecord | np.ndarray | None = None,
    progress: bool | None = False,
    **draw_kwargs: Any,
) -> list[np.ndarray]:
    """Draw a recorded episode, frame ``i`` being ``draw_episode(record, world, upto=t_i + 1)``.

    Parameters
    ----------
    record : EpisodeRecord
        The episode.
    world : World, optional
        The world of its scenario (TL fields); built from ``record.scenario`` when None.
    every : int
        Draw every ``every``-th recorded time (and always the last).
    dpi : float
        Pixels per inch of the frames.
    figsize : (float, float)
        Figure (width, height) in inches.
    fixed_view : bool
        Draw every frame on the axes of the whole episode (the default: the picture does not
        jump and the GIF's frame deltas stay small); False: on the axes of the episode so far
        (``draw_episode(record.head(t_i + 1))``).
    reference : EpisodeRecord or array_like, optional
        Another agent's run of the same episode (:func:`~bot_env.render.checks.check_reference`).
    progress : bool or None
        A tqdm bar over the frames: True always, None only on a terminal, False never.
    **draw_kwargs
        Passed to :func:`~bot_env.render.episode.draw_episode` (``label``, ...).

    Returns
    -------
    list of np.ndarray
        RGB frames, each (H, W, 3) uint8, H = ``round(height * dpi)``, W = ``round(width * dpi)``.

    Raises
    ------
    ConfigError
        If ``every`` or ``dpi`` is out of range, or ``record`` or ``reference`` is not valid.
    """
    from bot_env.render.checks import check_record, check_reference
    from bot_env.world import World

    record = check_record(record)
    world = World(record.scenario) if world is None else world
    dpi = as_float(dpi, "dpi", gt=0.0, le=600.0, unit="dots per inch")
    times = _frame_times(record.n_times, every)
    ref = None if reference is None else check_reference(reference, record)
    return [
        _frame(record, world, t, ref, fixed_view, dpi, figsize, draw_kwargs)
        for t in _with_progress(times, progress)
    ]


def _with_progress(times: list[int], progress: bool | None) -> Iterable[int]:
    """``times``, through a tqdm bar over the frames unless ``progress`` is False."""
    if progress is False:
        return times
    from tqdm.auto import tqdm

    return tqdm(times, desc="frames", unit="frame", disable=None if progress is None else False)


def _frame(
    record: EpisodeRecord,
    world: World,
    t: int,
    ref: EpisodeRecord | np.ndarray | None,
    fixed_view: bool,
    dpi: float,
    figsize: tuple[float, float],
    draw_kwargs: dict[str, Any],
) -> np.ndarray:
    """The frame of recorded time ``t`` (see :func:`episode_frames`), RGB (H, W, 3) uint8."""
    from bot_env.render.episode import draw_episode, figure_to_rgb

    upto: int | None = t + 1
    if not fixed_view:  # the episode so far, on its own axes
        record, upto = record.head(t + 1), None
        if ref is not None:
            ref = ref[: t + 1] if isinstance(ref, np.ndarray) else ref.head(t + 1)
    drawn = draw_episode(record, world, upto=upto, reference=ref, figsize=figsize, **draw_kwargs)
    drawn.figure.set_dpi(dpi)
    return figure_to_rgb(drawn.figure)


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


def ramp_samples(cmap: str, n: int) -> np.ndarray:
    """``n`` colours of the colour map ``cmap`` evenly spaced along its ramp, (n, 3) int64.

    Evenly in RGB arc length, not in the map's parameter, so that no colour of the map is
    farther than about half a step from one of them. Both ends are included.
    """
    import matplotlib

    fine = np.round(255 * matplotlib.colormaps[cmap](np.linspace(0.0, 1.0, 256))[:, :3])
    fine = fine.astype(np.int64)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(fine, axis=0), axis=1))])
    pick = np.searchsorted(arc, np.linspace(0.0, arc[-1], max(2, n)) - 1e-9)
    return fine[np.clip(pick, 0, len(fine) - 1)]


def _on_ramp(rgb: np.ndarray, cmap: str) -> np.ndarray:
    """For each colour (N, 3), whether it is within ``RAMP_TOLERANCE`` of the map's ramp."""
    fine = ramp_samples(cmap, 256)
    nearest = fine[_nearest(rgb, fine)]
    return np.linalg.norm(rgb - nearest, axis=1) <= RAMP_TOLERANCE


def _palette(sample: np.ndarray, colors: int, cmap: str | None = TL_CMAP) -> np.ndarray:
    """An RGB palette (colors, 3) uint8 for the pixels of ``sample`` (N, 3), in this order.

    1. The figure's flat colours (``style.FIGURE_COLORS``) that occur exactly, and the half tint
       towards white of the line colours among them (``style.LINE_COLORS``) if pixels near it
       occur (anti-aliased line edges keep the line's hue).
    2. If ``RAMP_MIN_SHARE`` of the pixels lie on ``cmap``'s ramp, ``PALETTE_RAMP_SHARE`` of the
       palette (at most ``PALETTE_RAMP_MAX``) evenly along it (:func:`ramp_samples`).
    3. A median cut, on three quarters of what is left, of the pixels not of a flat colour.
    4. Most frequent first, colours missed by more than ``PALETTE_MISS`` (RGB distance) that
       cover at least ``PALETTE_MIN_SHARE`` of the sample.

    A median cut alone spends its colours on the large colour-mapped areas, merging the thin
    track lines into grey and the scale's narrow dark-red end into orange.
    """
    uniq, counts = np.unique(_pack(sample), return_counts=True)
    rgb_all = _unpack(uniq)
    entries = _flat_entries(uniq, counts, rgb_all, colors, len(sample))
    kept = np.isin(uniq, _pack(np.array(entries))) if entries else np.zeros(len(uniq), bool)
    rest = ~kept
    if cmap is not None:
        entries += _ramp_entries(rgb_all, counts, rest, cmap, colors, len(entries), len(sample))
    budget = colors - len(entries)
    entries += _median_cut_entries(rgb_all, counts, rest, budget - budget // 4)
    pal = np.array(entries, dtype=np.int64).reshape(-1, 3)
    pal = _add_missed_colors(pal, rgb_all, counts, colors, len(sample))
    pal = np.unique(pal, axis=0) if len(pal) else pal
    return pal.astype(np.uint8)


def _flat_entries(
    uniq: np.ndarray, counts: np.ndarray, rgb_all: np.ndarray, colors: int, n_pixels: int
) -> list[np.ndarray]:
    """Step 1 of :func:`_palette`: the flat colours that occur, and the lines' half tints.

    ``uniq``: the sample's packed colours (``rgb_all`` unpacked), ``counts`` their pixels.
    """
    from matplotlib.colors import to_rgb

    entries: list[np.ndarray] = []
    present = set(uniq.tolist())
    for name in FIGURE_COLORS:
        c = np.round(255 * np.array(to_rgb(name))).astype(np.int64)
        if len(entries) < colors and int(_pack(c[None])[0]) in present:
            if not any((e == c).all() for e in entries):
                entries.append(c)
    for name in LINE_COLORS:
        c = np.round(255 * np.array(to_rgb(name))).astype(np.int64)
        if len(entries) >= colors or int(_pack(c[None])[0]) not in present:
            continue
        tint = np.round((c + 255) / 2).astype(np.int64)
        near = np.linalg.norm(rgb_all - tint, axis=1) <= TINT_TOLERANCE
        if counts[near].sum() >= PALETTE_MIN_SHARE * n_pixels:
            entries.append(tint)
    return entries


def _ramp_entries(
    rgb_all: np.ndarray,
    counts: np.ndarray,
    rest: np.ndarray,
    cmap: str,
    colors: int,
    n_entries: int,
    n_pixels: int,
) -> list[np.ndarray]:
    """Step 2 of :func:`_palette`: samples of the ramp of ``cmap``, if enough pixels are on it."""
    on_ramp = _on_ramp(rgb_all, cmap) & rest
    if counts[on_ramp].sum() >= RAMP_MIN_SHARE * n_pixels:
        n_ramp = min(PALETTE_RAMP_MAX, int(PALETTE_RAMP_SHARE * colors), colors - n_entries)
        if n_ramp >= 2:
            return list(ramp_samples(cmap, n_ramp))
    return []


def _median_cut_entries(
    rgb_all: np.ndarray, counts: np.ndarray, rest: np.ndarray, n_cut: int
) -> list[np.ndarray]:
    """Step 3 of :func:`_palette`: a median cut to ``n_cut`` colours of the ``rest`` pixels."""
    from PIL import Image

    if n_cut < 1 or not rest.any():
        return []
    # the other pixels, each colour repeated by its count (a 1-row image for Pillow)
    pixels = np.repeat(rgb_all[rest], counts[rest], axis=0).astype(np.uint8)
    img = Image.fromarray(pixels[None, :, :])
    cut = img.quantize(
        colors=min(n_cut, 256), method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE
    )
    pal = np.array((cut.getpalette() or [])[: 3 * n_cut], dtype=np.int64).reshape(-1, 3)
    used = np.unique(np.asarray(cut).ravel())  # Pillow pads small palettes with black
    return [c for c in pal[used[used < len(pal)]]]


def _add_missed_colors(
    pal: np.ndarray, rgb_all: np.ndarray, counts: np.ndarray, colors: int, n_pixels: int
) -> np.ndarray:
    """Step 4 of :func:`_palette`: ``pal`` plus the frequent colours it misses by far."""
    keep = counts >= PALETTE_MIN_SHARE * n_pixels
    order = np.argsort(-counts[keep], kind="stable")
    rgb = rgb_all[keep][order]
    miss = np.full(len(rgb), np.inf)
    if len(pal):
        miss = np.linalg.norm(rgb - pal[_nearest(rgb, pal)], axis=1)
    extra: list[np.ndarray] = []
    for c, d in zip(rgb, miss, strict=True):
        if len(pal) + len(extra) >= colors:
            break
        if d > PALETTE_MISS and all(np.linalg.norm(c - e) > PALETTE_MISS for e in extra):
            extra.append(c)
    if extra:
        pal = np.concatenate([pal, np.array(extra)])
    return pal


def quantize_frames(
    frames: Sequence[np.ndarray], colors: int = DEFAULT_COLORS, cmap: str | None = TL_CMAP
) -> np.ndarray:
    """Map every frame to one shared palette (:func:`_palette`), without dithering.

    Unchanged pixels stay identical between frames and flat regions flat: the GIF stores only
    what changed, and compresses well.

    Parameters
    ----------
    frames : sequence of np.ndarray, each (H, W, 3) uint8
        The frames.
    colors : int
        Palette size, in [2, 255].
    cmap : str or None
        Matplotlib colour map whose ramp the palette samples when the frames show it
        (default: the TL scale's); None: no samples reserved.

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
    pal = _palette(sample, colors, cmap)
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

    One palette (:func:`quantize_frames`), Pillow's frame deltas (unchanged pixels are
    transparent); Pillow merges consecutive identical frames into one.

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

    Raises
    ------
    ConfigError
        For no frames, frames not all (H, W, 3) uint8 of one shape, ``fps`` out of range, or a
        path not ending in ``.gif``.
    """
    import imageio.v3 as iio

    frames = _check_frames(frames)
    fps = check_fps(fps)
    path = check_gif_path(path)
    loop = as_int(loop, "loop", ge=0)
    data = quantize_frames(frames, colors)
    path.parent.mkdir(parents=True, exist_ok=True)
    iio.imwrite(
        path, data, plugin="pillow", is_batch=True, loop=loop, duration=1000.0 / fps, optimize=True
    )
    return path
