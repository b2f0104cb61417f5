"""Episodes started from what the carrier knows now: :class:`BranchSimulator`.

A planner that simulates its own future - rollout over a learned policy
(:mod:`agents.planning.rollout`) - needs the env's dynamics from the *present* state, not from a
reset: the carrier where it is, its onboard TMA as it is, and a target (and its measurement noise
and detection draws) that the planner draws from its own belief. :class:`BranchSimulator` is a
:class:`~bot_env.envs.vector_env.BOTVectorEnv` whose N episodes (*branches*) start with
:meth:`BranchSimulator.start` from such a state and then step exactly as the vector env does:
the same carrier motion, losses and costs, detections and measurements, batched UKF, masks and
observations (planner features included).

What a branch starts from is only what an agent may know (:class:`BranchState`, built from a
step's decision view by :meth:`BranchState.from_decision`): the time, the carrier's present and
previous positions (its own motion), and its TMA's mean and covariance. The target states, noise
and detection draws of each branch are the caller's (sampled from its belief); the env's truth is
never read. This module imports nothing of ``agents``.

Exactness. A branch started from an env's present state, with the env's true future target states
and its own noise streams, repeats the env's episode bit for bit (with the numba TMA kernel, as
the vector env) as long as the TMA's divergence test fires in neither: the branch's filter starts
with the present mean and covariance but, as after :meth:`TargetTracker.set_state`, with an empty
divergence-test window and re-initialisation buffer (the agent does not see the past
measurements). ``tests/agents/planning/test_rollout_rl.py`` checks it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from bot_env.envs.vector_env import BOTVectorEnv
from bot_env.mission import Mission
from bot_env.validation import fail


@dataclass(frozen=True)
class BranchState:
    """The carrier's own knowledge at a decision: where branches start.

    Attributes
    ----------
    time_index : int
        Present time index t0 (prefix included).
    steps_remaining : int
        Controlled steps left R (>= 1).
    carrier_position : np.ndarray, shape (3,)
        Present position (m).
    carrier_previous : np.ndarray, shape (3,)
        Position one step earlier (m): the carrier's present velocity is their difference over
        the time step (at ``time_index`` 0 the nominal course's, as in BOTEnv).
    tma_mean : np.ndarray, shape (K, 5) or None
        TMA estimates (x, vx, y, vy, f0), read where ``tma_initialized`` (None: no TMA).
    tma_cov : np.ndarray, shape (K, 5, 5) or None
        Their covariances.
    tma_initialized : np.ndarray of bool, shape (K,) or None
        Which targets have a track.
    """

    time_index: int
    steps_remaining: int
    carrier_position: np.ndarray
    carrier_previous: np.ndarray
    tma_mean: np.ndarray | None = None
    tma_cov: np.ndarray | None = None
    tma_initialized: np.ndarray | None = None

    @classmethod
    def from_decision(cls, info: Mapping[str, Any], carrier_previous: np.ndarray) -> BranchState:
        """The state of a decision view (``decision_view(info)``) and the previous position.

        Parameters
        ----------
        info : mapping
            A step's decision view: ``time_index``, ``steps_remaining``, ``carrier_position``
            and, with TMA, ``tma_mean``, ``tma_cov``, ``tma_initialized``.
        carrier_previous : np.ndarray, shape (3,)
            The carrier's position at the previous time (its own memory:
            :func:`prefix_positions` for the first decision).
        """
        tma = "tma_mean" in info
        return cls(
            time_index=int(info["time_index"]),
            steps_remaining=int(info["steps_remaining"]),
            carrier_position=np.array(info["carrier_position"], dtype=float),
            carrier_previous=np.array(carrier_previous, dtype=float),
            tma_mean=np.array(info["tma_mean"], dtype=float) if tma else None,
            tma_cov=np.array(info["tma_cov"], dtype=float) if tma else None,
            tma_initialized=np.array(info["tma_initialized"], dtype=bool) if tma else None,
        )


def prefix_positions(mission: Mission, steps: int) -> np.ndarray:
    """The carrier's positions (steps + 1, 3) (m) on its nominal course from the start.

    As BOTEnv moves it through the filtering-only prefix (zero moves, same float operations):
    what the carrier knows of its own past at the first decision.
    """
    out = np.empty((steps + 1, 3))
    out[0] = mission.scenario.carrier.position
    zero = np.zeros(3)
    for t in range(steps):
        out[t + 1] = out[t] + mission.nominal[t] + zero
    return out


class BranchSimulator(BOTVectorEnv):
    """N episodes started from a present state and sampled futures (see the module docstring).

    Built as :class:`~bot_env.envs.vector_env.BOTVectorEnv` (``BranchSimulator(scenario,
    num_envs=N, field_cache=None, observation_features=None, **overrides)``); call
    :meth:`start` instead of ``reset``, then ``step`` at most ``state.steps_remaining`` times
    (the branches end together, with ``terminated`` True at the last step).
    """

    def start(
        self,
        state: BranchState,
        targets: np.ndarray,
        meas_noise: np.ndarray,
        detect_draws: np.ndarray,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start every branch from ``state`` with its own target future and noise.

        Parameters
        ----------
        state : BranchState
            The present (the same for all branches).
        targets : np.ndarray, shape (N, R + 1, K, 4)
            Each branch's target states (x, vx, y, vy) at times t0 .. t0 + R (m, m/s); row 0
            is the present state (it is not observed again).
        meas_noise : np.ndarray, shape (N, R, K, 2)
            Standard normal bearing and frequency noise of the measurements at t0 + 1 .. t0 + R.
        detect_draws : np.ndarray, shape (N, R, K)
            Uniform [0, 1) detection draws at t0 + 1 .. t0 + R.

        Returns
        -------
        obs : np.ndarray, float32 (N, obs_dim)
            Each branch's present observation, as the env would build it from that state.
        info : dict
            ``action_mask`` (N, n_actions) and ``no_feasible_move`` (N,) of the present decision.

        Raises
        ------
        ConfigError
            For a state outside the mission or arrays of the wrong shape.
        """
        sc, n, k = self.scenario, self.num_envs, self.n_targets
        t0, r = int(state.time_index), int(state.steps_remaining)
        if not 1 <= r <= sc.horizon_steps or t0 + r > sc.total_steps or t0 < 0:
            raise fail(
                "BranchState",
                f"time_index {t0}, steps_remaining {r}",
                f"1 <= steps_remaining <= {sc.horizon_steps}, time_index + steps_remaining "
                f"<= {sc.total_steps}",
            )
        for name, arr, shape in (
            ("targets", targets, (n, r + 1, k, 4)),
            ("meas_noise", meas_noise, (n, r, k, 2)),
            ("detect_draws", detect_draws, (n, r, k)),
        ):
            if np.shape(arr) != shape:
                raise fail(f"BranchSimulator.start: {name}", f"shape {np.shape(arr)}", f"{shape}")
        rows = self._all
        self._targets[:, t0 : t0 + r + 1] = targets
        self._meas_noise[:, t0 + 1 : t0 + r + 1] = meas_noise
        self._detect_draws[:, t0 + 1 : t0 + r + 1] = detect_draws
        self._carrier[:] = state.carrier_position
        self._carrier_prev[:] = state.carrier_previous
        self._t[:] = t0
        self._controlled[:] = sc.horizon_steps - r
        self._started[:] = True
        self._autoreset[:] = False
        self._warned_no_move[:] = False
        if self.tma is not None:
            self._set_tracks(state)
        self._mask[:] = self._compute_mask(rows)
        self._obs[:] = self._observation(rows)
        info = {"action_mask": self._mask.copy(), "no_feasible_move": self._no_feasible_move.copy()}
        return self._obs.copy(), info

    def _set_tracks(self, state: BranchState) -> None:
        """Every branch's TMA: the present estimates, as after ``TargetTracker.set_state``.

        The track's step count is the present time (a track counts its steps from the target
        law's time 0); the divergence test and re-initialisation buffer start empty; the last
        good state (for repairs) is the estimate when it has sigma points.
        """
        tr = self.tma
        assert tr is not None
        if state.tma_mean is None or state.tma_cov is None or state.tma_initialized is None:
            raise fail("BranchState.tma_mean", None, "the TMA estimates of a TMA scenario")
        envs = self._all
        tr.reset(envs)
        n, t0 = envs.size, int(state.time_index)
        for q in np.flatnonzero(state.tma_initialized).tolist():
            x = np.asarray(state.tma_mean[q], dtype=float)
            p = np.asarray(state.tma_cov[q], dtype=float)
            if not (np.all(np.isfinite(x)) and np.all(np.isfinite(p))):
                raise fail(f"BranchState.tma_mean[{q}]", x.tolist(), "a finite estimate")
            filters = tr.filter_index(envs, np.full(n, q))
            tr.start_from(filters, np.tile(x, (n, 1)), np.tile(p, (n, 1, 1)), np.full(n, t0))


__all__ = ["BranchSimulator", "BranchState", "prefix_positions"]
