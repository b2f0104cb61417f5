"""Optional observation features: ``observation_features="planner"`` of BOTEnv / BOTVectorEnv.

For every action ``a``, the expected stage cost of the next step if ``a`` is sent now, under the
carrier's present belief (docs/scenarios.md, "Observation option: planner features")::

    feature[a] = mean_s c(p_t + d_t + offset[b(a)], w_{t+1}^s) / 100     (dB / 100)

with ``b(a)`` the move the env applies for ``a`` and ``w_{t+1}^s = F (m + L z0^s) + K sigma_eps
eps^s`` (``PLANNER_DRAWS`` draws from normals seeded by the scenario's name). The Cholesky factor,
the mapping and the mean are numba kernels (no BLAS), so a row does not depend on its batch.
Bounds ``[0, 5]``: a stage cost is a sum of non-negative losses, below 140 dB in the shipped
oceans (a value outside is clipped with the observation's warning).
"""

from __future__ import annotations

import math
import zlib
from typing import Any

import numpy as np
from numba import njit

from bot_env.acoustics.kernels import pair_costs_kernel
from bot_env.mission import Mission
from bot_env.validation import fail

#: the allowed values of ``observation_features`` (None: the default observation)
OBSERVATION_FEATURES = ("planner",)
#: number of common standard-normal draws of the next target state
PLANNER_DRAWS = 16
#: extra entropy word of the draws' generator (with the scenario name's CRC-32)
PLANNER_STREAM = 0x91A7
#: features are the expected cost in dB divided by this
PLANNER_SCALE_DB = 100.0
#: bounds of a feature (dB / 100)
PLANNER_LOW, PLANNER_HIGH = 0.0, 5.0
#: a Cholesky pivot at or below this fraction of its diagonal entry counts as zero
PIVOT_TOLERANCE = 1e-12


def check_observation_features(value: Any) -> str | None:
    """``value`` if it is None or one of :data:`OBSERVATION_FEATURES`, else a ConfigError."""
    if value is None or (isinstance(value, str) and value in OBSERVATION_FEATURES):
        return value
    allowed = "None or " + " or ".join(repr(v) for v in OBSERVATION_FEATURES)
    raise fail("observation_features", value, allowed)


def feature_bounds(observation_features: str | None, n_actions: int) -> tuple[np.ndarray, ...]:
    """Low and high bounds (float64, (n_features,)) of the features of an option value."""
    if check_observation_features(observation_features) is None:
        return np.zeros(0), np.zeros(0)
    return np.full(n_actions, PLANNER_LOW), np.full(n_actions, PLANNER_HIGH)


@njit(cache=True)
def psd_cholesky(cov: np.ndarray) -> np.ndarray:
    """Lower Cholesky factor ``L`` (4, 4) of the symmetric part of ``cov`` (4, 4).

    A pivot at or below ``PIVOT_TOLERANCE`` times its diagonal entry (e.g. the zero covariance
    of a known state) gives a zero column; else equal to ``np.linalg.cholesky`` to rounding.
    """
    n = cov.shape[0]
    c = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            c[i, j] = 0.5 * (cov[i, j] + cov[j, i])
    out = np.zeros((n, n))
    for j in range(n):
        d = c[j, j]
        for k in range(j):
            d -= out[j, k] * out[j, k]
        if not d > PIVOT_TOLERANCE * abs(c[j, j]):
            continue
        ljj = math.sqrt(d)
        out[j, j] = ljj
        for i in range(j + 1, n):
            s = c[i, j]
            for k in range(j):
                s -= out[i, k] * out[j, k]
            out[i, j] = s / ljj
    return out


@njit(cache=True)
def next_target_xy(
    mean: np.ndarray,
    cov: np.ndarray,
    z0: np.ndarray,
    eps: np.ndarray,
    transition: np.ndarray,
    gain: np.ndarray,
) -> np.ndarray:
    """Horizontal positions (m, (n, S, K, 2)) of the S draws of the next target state.

    ``w_{t+1} = F (m + L z0) + G eps`` per target, with ``L = psd_cholesky(cov)``.

    Parameters
    ----------
    mean, cov : float64 (n, K, 4), (n, K, 4, 4)
        Each row's belief of each target.
    z0, eps, transition, gain : float64 (S, K, 4), (S, K, 2), (K, 4, 4), (K, 4, 2)
        The common standard normals, each target's ``F`` and ``K sigma_eps``.
    """
    n, k = mean.shape[0], mean.shape[1]
    s_n = z0.shape[0]
    out = np.empty((n, s_n, k, 2))
    w0 = np.empty(4)
    for i in range(n):
        for q in range(k):
            root = psd_cholesky(cov[i, q])
            f = transition[q]
            g = gain[q]
            for s in range(s_n):
                for r in range(4):
                    acc = mean[i, q, r]
                    for c in range(r + 1):  # L is lower triangular
                        acc += root[r, c] * z0[s, q, c]
                    w0[r] = acc
                for j in range(2):  # x (row 0) and y (row 2) of F w0 + G eps
                    r = 2 * j
                    acc = 0.0
                    for c in range(4):
                        acc += f[r, c] * w0[c]
                    for c in range(2):
                        acc += g[r, c] * eps[s, q, c]
                    out[i, s, q, j] = acc
    return out


@njit(cache=True)
def mean_costs_kernel(
    positions: np.ndarray,
    offsets: np.ndarray,
    target_xy: np.ndarray,
    cw_values: np.ndarray,
    cs_values: np.ndarray,
    grid: np.ndarray,
    cw_alpha: np.ndarray,
    cs_alpha: np.ndarray,
    weights: np.ndarray,
    hide: np.ndarray,
) -> np.ndarray:
    """Mean stage cost (dB, (n, A)) of every move of every row against its draws.

    Parameters
    ----------
    positions, offsets : float64 (n, 3), (A, 3)
        Each row's carrier position plus its nominal displacement, and the lattice's moves (m).
    target_xy : float64 (n, S, K, 2)
        Each row's draws (:func:`next_target_xy`).
    cw_values, ..., hide
        The packed fields and cost of ``World.packed_fields`` (``pair_costs_kernel``'s).
    """
    n, a_n = positions.shape[0], offsets.shape[0]
    out = np.empty((n, a_n))
    pos = np.empty((a_n, 3))
    for i in range(n):
        for a in range(a_n):
            for c in range(3):
                pos[a, c] = positions[i, c] + offsets[a, c]
        costs = pair_costs_kernel(
            pos, target_xy[i], cw_values, cs_values, grid, cw_alpha, cs_alpha, weights, hide
        )
        for a in range(a_n):
            out[i, a] = row_mean(costs[a])
    return out


@njit(cache=True)
def row_mean(values: np.ndarray) -> float:
    """``sum(values) / len(values)``, summed in order."""
    total = 0.0
    for v in values:
        total += v
    return total / values.shape[0]


class PlannerFeatures:
    """The planner features of one scenario.

    Parameters
    ----------
    mission, n_draws : Mission, int
        The scenario's static model (lattice, course, motion models, world); the draws S.

    Attributes
    ----------
    z0, eps : np.ndarray, shapes (S, K, 4), (S, K, 2)
        Standard normals of each target's present state and acceleration over the step.
    prior_mean, prior_cov : np.ndarray, shapes (total_steps + 1, K, 4) and (..., 4, 4)
        Each target's prior law at every time index.
    """

    def __init__(self, mission: Mission, n_draws: int = PLANNER_DRAWS) -> None:
        sc = mission.scenario
        self.mission = mission
        self.world = mission.world
        self.lattice = mission.lattice
        self.n_targets = k = mission.n_targets
        self.n_actions = self.lattice.n_actions
        rng = np.random.default_rng([PLANNER_STREAM, zlib.crc32(sc.name.encode("utf-8"))])
        z = rng.standard_normal((n_draws, k, 6))
        self.z0 = np.ascontiguousarray(z[:, :, :4])
        self.eps = np.ascontiguousarray(z[:, :, 4:])
        models = mission.target_models
        self._f = np.stack([m.transition for m in models])
        self._g = np.stack([m.noise_gain * m.sigma_eps for m in models])
        steps = mission.total_steps
        self.prior_mean = np.empty((steps + 1, k, 4))
        self.prior_cov = np.empty((steps + 1, k, 4, 4))
        for q, (tgt, model) in enumerate(zip(sc.targets, models, strict=True)):
            m = np.asarray(tgt.initial_mean, dtype=float)
            c = np.asarray(tgt.initial_cov, dtype=float)
            f, qn = model.transition, model.process_covariance
            for t in range(steps + 1):  # NCVTargetModel.moments(m0, c0, t), step by step
                self.prior_mean[t, q], self.prior_cov[t, q] = m, c
                m, c = f @ m, f @ c @ f.T + qn
        self._offsets = np.ascontiguousarray(self.lattice.offsets, dtype=float)
        # the distances of ActionLattice.nearest_feasible, for every requested move at once
        self._dist = np.stack([np.linalg.norm(self._offsets - o, axis=1) for o in self._offsets])
        self._nominal = mission.nominal

    def applied_actions(self, masks: np.ndarray) -> np.ndarray:
        """The move applied (int64 (n, A)) for each action under each mask (bool (n, A)).

        ``a`` where the mask allows it, else :meth:`ActionLattice.nearest_feasible`'s.
        """
        out = np.broadcast_to(np.arange(self.n_actions), masks.shape).copy()
        rows = np.flatnonzero(~masks.all(axis=1))  # only rows with a masked move need a search
        if rows.size:
            sub = masks[rows]
            d = np.where(sub[:, None, :], self._dist[None], np.inf)
            out[rows] = np.where(sub, out[rows], np.argmin(d, axis=2))
        return out

    def next_xy(
        self, t: np.ndarray, mean: np.ndarray, cov: np.ndarray, known: np.ndarray
    ) -> np.ndarray:
        """Horizontal positions (m, (n, S, K, 2)) of each row's draws of the next state.

        Drawn at times ``t`` (n,) from the belief (:meth:`bot_env.sim.core.Simulator.belief`),
        or from the prior law for a target without a track.
        """
        tt = np.minimum(np.asarray(t, dtype=np.int64), self.mission.total_steps)
        m = np.where(known[..., None], mean, self.prior_mean[tt])
        c = np.where(known[..., None, None], cov, self.prior_cov[tt])
        m, c = np.ascontiguousarray(m, dtype=float), np.ascontiguousarray(c, dtype=float)
        return next_target_xy(m, c, self.z0, self.eps, self._f, self._g)

    def expected_costs(
        self,
        positions: np.ndarray,
        t: np.ndarray,
        masks: np.ndarray,
        mean: np.ndarray,
        cov: np.ndarray,
        known: np.ndarray,
    ) -> np.ndarray:
        """Expected next-step cost (dB, float64 (n, A)) of each action of each row.

        Parameters
        ----------
        positions, t : np.ndarray, shapes (n, 3), (n,)
            Carrier positions now (m) and present time indices.
        masks : np.ndarray of bool, shape (n, A)
            The moves the env accepts for the next step (its ``action_mask``).
        mean, cov, known : np.ndarray, shapes (n, K, 4), (n, K, 4, 4), (n, K)
            The belief (:meth:`bot_env.sim.core.Simulator.belief`).
        """
        t = np.asarray(t, dtype=np.int64)
        xy = self.next_xy(t, mean, cov, known)
        d = self._nominal[np.minimum(t, self.mission.total_steps - 1)]
        start = np.ascontiguousarray(np.asarray(positions, dtype=float) + d)
        packed = self.world.packed_fields()  # cached by the world (never pickled with us)
        if packed is not None:
            costs = mean_costs_kernel(start, self._offsets, xy, *packed)
        else:  # fields on different grids, or no reciprocity: World.pair_costs, row by row
            costs = np.empty((start.shape[0], self.n_actions))
            for i in range(start.shape[0]):
                matrix = self.world.pair_costs(start[i] + self._offsets, xy[i])
                costs[i] = [row_mean(row) for row in matrix]
        applied = self.applied_actions(np.asarray(masks, dtype=bool))
        return np.take_along_axis(costs, applied, axis=1)

    def features(
        self,
        positions: np.ndarray,
        t: np.ndarray,
        masks: np.ndarray,
        mean: np.ndarray,
        cov: np.ndarray,
        known: np.ndarray,
    ) -> np.ndarray:
        """:meth:`expected_costs` in observation units (dB / 100, float64 (n, A))."""
        return self.expected_costs(positions, t, masks, mean, cov, known) / PLANNER_SCALE_DB


def make_features(observation_features: str | None, mission: Mission) -> PlannerFeatures | None:
    """The feature computer of an option value (None for the default observation)."""
    if check_observation_features(observation_features) is None:
        return None
    return PlannerFeatures(mission)


__all__ = [
    "OBSERVATION_FEATURES",
    "PLANNER_DRAWS",
    "PLANNER_HIGH",
    "PLANNER_LOW",
    "PLANNER_SCALE_DB",
    "PlannerFeatures",
    "check_observation_features",
    "feature_bounds",
    "make_features",
    "mean_costs_kernel",
    "next_target_xy",
    "psd_cholesky",
]
