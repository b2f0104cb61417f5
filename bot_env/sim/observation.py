"""The observation of an episode: what the carrier knows, as a float32 vector.

``4 + 9 K`` entries from the carrier's belief (:class:`bot_env.envs.bot_env.BOTEnv`'s
observation table), then the planner features if asked for (:mod:`bot_env.sim.features`).
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces
from numba import njit

from bot_env.sim.features import feature_bounds

# bounds: generous physical limits (km, m/s, log10(m)), so that a policy's input stays inside
CARRIER_LOW = np.array([0.0, -1.0, -1.0, 0.0])
CARRIER_HIGH = np.array([11.0, 1.0, 1.0, 1.0])
TARGET_LOW = np.array([-1000.0, -1000.0, -200.0, -200.0, 0.0, 0.0, 0.0, -1.0, 0.0])
TARGET_HIGH = np.array([1000.0, 1000.0, 200.0, 200.0, 11.0, 8.0, 8.0, 1.0, 1.0])
#: entries per target
TARGET_ENTRIES = 9


def observation_space(
    n_targets: int, observation_features: str | None = None, n_actions: int = 0
) -> spaces.Box:
    """The observation space of an env with ``n_targets`` targets (and ``n_actions`` features).

    With ``observation_features="planner"``, each feature in ``[PLANNER_LOW, PLANNER_HIGH]``.
    """
    f_low, f_high = feature_bounds(observation_features, n_actions)
    low = np.concatenate([CARRIER_LOW, np.tile(TARGET_LOW, n_targets), f_low])
    high = np.concatenate([CARRIER_HIGH, np.tile(TARGET_HIGH, n_targets), f_high])
    return spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)


@njit(cache=True)
def observation_rows(
    rows: np.ndarray,
    t: np.ndarray,
    controlled: np.ndarray,
    horizon: int,
    carrier: np.ndarray,
    carrier_v: np.ndarray,
    sin_heading: np.ndarray,
    cos_heading: np.ndarray,
    mean: np.ndarray,
    cov: np.ndarray,
    known: np.ndarray,
    target_depth: np.ndarray,
) -> np.ndarray:
    """The first ``4 + 9 K`` entries of the observations of episodes ``rows``, float64 (n, d).

    Parameters
    ----------
    rows, horizon : np.ndarray of int64 (n,), int
        The episodes; the controlled steps of a mission.
    t, controlled, carrier : np.ndarray, shapes (N,), (N,), (N, 3)
        Every episode's :class:`~bot_env.sim.state.EpisodeArrays` entries.
    carrier_v, target_depth : np.ndarray, shapes (n, 2), (K,)
        The episodes' carrier velocities (m/s); each target's depth (m).
    sin_heading, cos_heading : np.ndarray, shape (T + 1,)
        Of the nominal heading at every time index.
    mean, cov, known : np.ndarray, shapes (n, K, 4), (n, K, 4, 4), (n, K)
        The episodes' belief (:class:`~bot_env.sim.state.Belief`).
    """
    n, k_n = mean.shape[0], mean.shape[1]
    out = np.zeros((n, 4 + TARGET_ENTRIES * k_n))
    for j in range(n):
        i = rows[j]
        out[j, 0] = carrier[i, 2] / 1000.0
        out[j, 1] = sin_heading[t[i]]
        out[j, 2] = cos_heading[t[i]]
        out[j, 3] = (horizon - controlled[i]) / horizon
        for k in range(k_n):
            col = 4 + TARGET_ENTRIES * k
            out[j, col + 4] = target_depth[k] / 1000.0
            if not known[j, k]:
                continue
            s, c = mean[j, k], cov[j, k]
            sx = math.sqrt(max(c[0, 0], 1.0))
            sy = math.sqrt(max(c[2, 2], 1.0))
            out[j, col + 0] = (s[0] - carrier[i, 0]) / 1000.0
            out[j, col + 1] = (s[2] - carrier[i, 1]) / 1000.0
            out[j, col + 2] = s[1] - carrier_v[j, 0]
            out[j, col + 3] = s[3] - carrier_v[j, 1]
            out[j, col + 5] = math.log10(sx)
            out[j, col + 6] = math.log10(sy)
            out[j, col + 7] = min(1.0, max(-1.0, c[0, 2] / (sx * sy)))
            out[j, col + 8] = 1.0
    return out


__all__ = [
    "CARRIER_HIGH",
    "CARRIER_LOW",
    "TARGET_HIGH",
    "TARGET_LOW",
    "observation_rows",
    "observation_space",
]
