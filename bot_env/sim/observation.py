"""The observation of an episode: what the carrier knows, as a float32 vector.

``4 + 9 K`` entries (see :class:`bot_env.envs.bot_env.BOTEnv`'s observation table): the
carrier's depth (km), the sine and cosine of the nominal heading of the next step, the fraction
of controlled steps remaining, and for each target its position and velocity relative to the
carrier, its depth, the log10 standard deviations and correlation of its position estimate and
whether it has one - all from the carrier's *belief* (the known state, with zero covariance,
in scenarios 1-2; the TMA posterior in 3-5). With ``observation_features="planner"`` the
planner features follow (:mod:`bot_env.sim.features`). Entries outside the documented bounds
(a diverged estimate) are clipped, and the caller is told which.
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces
from numba import njit

from bot_env.sim.features import feature_bounds

# Observation bounds: generous physical limits, so that a policy's input is always inside its
# space. Positions in km, velocities in m/s, log10 std in log10(m).
CARRIER_LOW = np.array([0.0, -1.0, -1.0, 0.0])
CARRIER_HIGH = np.array([11.0, 1.0, 1.0, 1.0])
TARGET_LOW = np.array([-1000.0, -1000.0, -200.0, -200.0, 0.0, 0.0, 0.0, -1.0, 0.0])
TARGET_HIGH = np.array([1000.0, 1000.0, 200.0, 200.0, 11.0, 8.0, 8.0, 1.0, 1.0])
#: entries per target
TARGET_ENTRIES = 9


def observation_space(
    n_targets: int, observation_features: str | None = None, n_actions: int = 0
) -> spaces.Box:
    """The observation space of an env with ``n_targets`` targets.

    With ``observation_features="planner"`` the ``n_actions`` planner features follow, each in
    ``[PLANNER_LOW, PLANNER_HIGH]`` (:mod:`bot_env.sim.features`).
    """
    f_low, f_high = feature_bounds(observation_features, n_actions)
    low = np.concatenate([CARRIER_LOW, np.tile(TARGET_LOW, n_targets), f_low])
    high = np.concatenate([CARRIER_HIGH, np.tile(TARGET_HIGH, n_targets), f_high])
    return spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)


@njit(cache=True)
def observation_rows(
    depth: np.ndarray,
    sin_heading: np.ndarray,
    cos_heading: np.ndarray,
    remaining: np.ndarray,
    carrier_xy: np.ndarray,
    carrier_v: np.ndarray,
    mean: np.ndarray,
    cov: np.ndarray,
    known: np.ndarray,
    target_depth: np.ndarray,
) -> np.ndarray:
    """The first ``4 + 9 K`` entries of n observations, float64 (n, 4 + 9 K).

    Parameters
    ----------
    depth : np.ndarray, shape (n,)
        Carrier depth (m).
    sin_heading, cos_heading : np.ndarray, shape (n,)
        Of the nominal heading of the next step.
    remaining : np.ndarray, shape (n,)
        Fraction of controlled steps remaining.
    carrier_xy, carrier_v : np.ndarray, shape (n, 2)
        Carrier position (m) and velocity (m/s).
    mean, cov : np.ndarray, shapes (n, K, 4), (n, K, 4, 4)
        The belief (x, vx, y, vy) and its covariance.
    known : np.ndarray of bool, shape (n, K)
        Which targets have an estimate.
    target_depth : np.ndarray, shape (K,)
        Each target's depth (m).
    """
    n, k_n = mean.shape[0], mean.shape[1]
    out = np.zeros((n, 4 + TARGET_ENTRIES * k_n))
    for i in range(n):
        out[i, 0] = depth[i] / 1000.0
        out[i, 1] = sin_heading[i]
        out[i, 2] = cos_heading[i]
        out[i, 3] = remaining[i]
        for k in range(k_n):
            col = 4 + TARGET_ENTRIES * k
            out[i, col + 4] = target_depth[k] / 1000.0
            if not known[i, k]:
                continue
            s, c = mean[i, k], cov[i, k]
            sx = math.sqrt(max(c[0, 0], 1.0))
            sy = math.sqrt(max(c[2, 2], 1.0))
            out[i, col + 0] = (s[0] - carrier_xy[i, 0]) / 1000.0
            out[i, col + 1] = (s[2] - carrier_xy[i, 1]) / 1000.0
            out[i, col + 2] = s[1] - carrier_v[i, 0]
            out[i, col + 3] = s[3] - carrier_v[i, 1]
            out[i, col + 5] = math.log10(sx)
            out[i, col + 6] = math.log10(sy)
            out[i, col + 7] = min(1.0, max(-1.0, c[0, 2] / (sx * sy)))
            out[i, col + 8] = 1.0
    return out


def clipped(obs: np.ndarray, box: spaces.Box) -> tuple[np.ndarray, list[int]]:
    """``obs`` (float32 (n, d)) clipped to ``box``, and the columns that were outside it."""
    out = np.clip(obs, box.low, box.high)
    if np.array_equal(out, obs):
        return obs, []
    return out, np.flatnonzero((out != obs).any(axis=0)).tolist()


__all__ = [
    "CARRIER_HIGH",
    "CARRIER_LOW",
    "TARGET_HIGH",
    "TARGET_LOW",
    "clipped",
    "observation_rows",
    "observation_space",
]
