"""The quantizer's metrics: diagonal scales that make positions and velocities commensurate.

The quantizer works on ``samples[:, t] * scales[t]`` with the Euclidean distance; a zero scale
removes a coordinate from the metric at that ``t``. ``benchmarks/quantization.py`` compares
the metrics.
"""

from __future__ import annotations

import numpy as np

from bot_env.validation import as_float, as_int

__all__ = ["time_to_go_scales", "whitened_scales"]


def time_to_go_scales(n_steps: int, dt: float, n_targets: int = 1) -> np.ndarray:
    """The time-to-go metric: positions in m, velocities times the time left ``(N - t) T``.

    Parameters
    ----------
    n_steps : int
        Horizon ``N`` (the chain has ``N + 1`` times).
    dt : float
        Time step ``T`` (s).
    n_targets : int
        Number of targets stacked in the state (``d = 4 n_targets``, order (x, vx, y, vy)
        per target).

    Returns
    -------
    np.ndarray, shape (N + 1, 4 n_targets)
        ``(1, (N - t) T, 1, (N - t) T)`` per target (metres of future displacement).
    """
    n_steps = as_int(n_steps, "n_steps", ge=0)
    dt = as_float(dt, "dt", gt=0, unit="s")
    n_targets = as_int(n_targets, "n_targets", ge=1)
    togo = (n_steps - np.arange(n_steps + 1)) * dt
    one = np.stack([np.ones_like(togo), togo, np.ones_like(togo), togo], axis=1)
    return np.tile(one, (1, n_targets))


def whitened_scales(samples: np.ndarray) -> np.ndarray:
    """The (diagonal) whitening metric: each coordinate divided by its marginal std at ``t``.

    Parameters
    ----------
    samples : np.ndarray, shape (NR, N + 1, d)
        Simulated trajectories.

    Returns
    -------
    np.ndarray, shape (N + 1, d)
        ``1 / std(samples[:, t, k])``; 0 where the std is 0 (a known coordinate).
    """
    std = np.asarray(samples, dtype=float).std(axis=0)
    out = np.zeros_like(std)
    np.divide(1.0, std, out=out, where=std > 0)
    return out
