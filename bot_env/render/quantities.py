"""The numbers the episode figure draws, computed from a record (no matplotlib here).

Carrier-target ranges, the stage cost the carrier would have had at every depth (the depth
panel's colour strip), the TMA 2-sigma ellipses and which of them are drawn, cell edges for
``pcolormesh`` and padded axis spans.
"""

from __future__ import annotations

import numpy as np

from bot_env.record import EpisodeRecord
from bot_env.world import World


def cost_by_depth(record: EpisodeRecord, world: World, depths: np.ndarray) -> np.ndarray | None:
    """Stage cost (dB) at each depth, at each recorded time's carrier position and targets.

    Parameters
    ----------
    record : EpisodeRecord
        The episode (its carrier's horizontal positions and its true targets).
    world : World
        The world of its scenario.
    depths : np.ndarray, shape (Z,) or (Z, T)
        Carrier depths (m): the same at every time, or one column per time.

    Returns
    -------
    np.ndarray of shape (Z, T), or None
        ``cost[i, t]``: the stage cost had the carrier been at depth ``depths[i]`` at time
        ``t`` (at its recorded horizontal position). None for the detect-and-hide cost in an
        ocean without reciprocity (C^S at every depth would need one PyRAM run per depth).
    """
    sc = record.scenario
    r = ranges_m(record)
    z = np.asarray(depths, dtype=float)
    z = z[:, None] if z.ndim == 1 else z
    cw = np.stack([f.tl(r[None, :, k], z) for k, f in enumerate(world.cw_fields)], axis=-1)
    if sc.cost.kind == "detection":
        cs = np.zeros_like(cw)  # not part of the cost
    elif world.cs_fields is not None:
        cs = np.stack([f.tl(r[None, :, k], z) for k, f in enumerate(world.cs_fields)], axis=-1)
    else:
        return None
    return np.asarray(sc.cost.stage_cost(cw, cs))


def ranges_m(record: EpisodeRecord) -> np.ndarray:
    """Carrier-target horizontal ranges (m), shape (T, K)."""
    c, w = record.carrier, record.targets
    return np.hypot(w[:, :, 0] - c[:, None, 0], w[:, :, 2] - c[:, None, 1])


def cell_edges(centres: np.ndarray, step: float) -> np.ndarray:
    """Cell edges around increasing centres (half-way between, half a step beyond the ends)."""
    c = np.asarray(centres, dtype=float)
    if c.size == 1:
        return np.array([c[0] - step / 2, c[0] + step / 2])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])


def ellipse_points(mean_xy: np.ndarray, cov_xy: np.ndarray, n_sigma: float = 2.0) -> np.ndarray:
    """Boundary of the n-sigma ellipse of a 2-D Gaussian, shape (64, 2)."""
    vals, vecs = np.linalg.eigh(0.5 * (cov_xy + cov_xy.T))
    theta = np.linspace(0.0, 2.0 * np.pi, 64)
    circle = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    return mean_xy + n_sigma * (circle * np.sqrt(np.clip(vals, 0.0, None))) @ vecs.T


def ellipse_times(record: EpisodeRecord, n: int, every: int) -> list[tuple[int, int]]:
    """The (time, target) pairs whose TMA 2-sigma ellipse is drawn among the first ``n`` times.

    Every ``every``-th recorded time and the latest one (``n - 1``), for each target whose
    estimate and covariance are finite then. Empty without TMA.
    """
    if record.tma_mean is None or record.tma_cov is None:
        return []
    out = []
    for i in range(n):
        if i % every and i != n - 1:
            continue
        for k in range(record.n_targets):
            if np.isfinite(record.tma_mean[i, k]).all() and np.isfinite(record.tma_cov[i, k]).all():
                out.append((i, k))
    return out


def padded_span(values: np.ndarray, margin: float, floor: float) -> tuple[float, float]:
    """(lo, hi) of the finite values widened by ``margin`` of their span (at least ``floor``)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    lo, hi = (float(v.min()), float(v.max())) if v.size else (0.0, 1.0)
    pad = max(margin * (hi - lo), floor)
    return lo - pad, hi + pad
