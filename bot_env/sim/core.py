"""The simulation core: N episodes of one scenario as arrays, and what advances them.

:class:`Simulator` is the one model of the world: the single env is a simulator of one
episode (:class:`bot_env.envs.bot_env.BOTEnv`), the vector env one of N
(:class:`bot_env.envs.vector_env.BOTVectorEnv`), and the planner's branches start one from the
carrier's present knowledge (:meth:`Simulator.start_branches`). docs/architecture.md ("One
step") says where each physical relation it calls lives. Each episode is computed apart from
the others, so episode i of a batch of N is the episode of a batch of one with the same draws.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from bot_env.acoustics.field import FieldLookupError
from bot_env.mission import Mission
from bot_env.models.sensor import PassiveSonarSensor
from bot_env.sim.branches import BranchState
from bot_env.sim.features import check_observation_features, make_features
from bot_env.sim.kernels import (
    advance_rows,
    clip_rows,
    estimates_rows,
    losses_rows,
    mask_rows,
    velocity_rows,
)
from bot_env.sim.observation import observation_rows, observation_space
from bot_env.sim.state import Belief, EpisodeArrays, EpisodeDraws, Outcome, TargetLaws
from bot_env.validation import fail

Observer = Callable[[Outcome], None]


def make_sensor(mission: Mission) -> PassiveSonarSensor:
    """The carrier's sonar of a scenario (its targets' source levels and tonals)."""
    sc = mission.scenario
    return PassiveSonarSensor(
        sc.sonar.equation,
        source_levels=np.array([t.source_level for t in sc.targets]),
        tonal_frequencies=np.array([t.tonal_frequency for t in sc.targets]),
        bearing_std_deg=sc.sonar.bearing_std_deg,
        frequency_std_hz=sc.sonar.frequency_std_hz,
        require_detection=sc.sonar.require_detection,
    )


def make_filter_bank(mission: Mission, n: int) -> Any:
    """The onboard TMA of ``n`` episodes (None in a scenario without TMA)."""
    sc = mission.scenario
    if sc.tma is None:
        return None
    from bot_env.tma import FilterBank, TargetLaw

    laws = [TargetLaw.from_target(t) for t in sc.targets]
    return FilterBank(sc.tma, sc.time_step, [t.model.sigma_eps for t in sc.targets], n, laws)


class Simulator:
    """N episodes of one scenario.

    Parameters
    ----------
    mission : Mission
        The scenario's static model (world, lattice, limits, course, targets' laws).
    n : int
        Number of episodes N.
    observation_features : None or "planner"
        Extra observation entries (:mod:`bot_env.sim.features`).

    Attributes
    ----------
    state, tma : EpisodeArrays, FilterBank or None
        The episodes' arrays and onboard TMA (None without TMA).
    sensor, observation_space : PassiveSonarSensor, gymnasium.spaces.Box
        The carrier's sonar; the space of one episode's observation.
    """

    def __init__(self, mission: Mission, n: int, observation_features: str | None = None) -> None:
        sc = mission.scenario
        self.mission = mission
        self.scenario = sc
        self.world = mission.world
        self.lattice = mission.lattice
        self.n = int(n)
        self.n_targets = k = sc.n_targets
        self.observation_features = check_observation_features(observation_features)
        self.features = make_features(self.observation_features, mission)
        self.observation_space = observation_space(
            k, self.observation_features, self.lattice.n_actions
        )
        self.sensor = make_sensor(mission)
        self.tma = make_filter_bank(mission, self.n)
        self.state = EpisodeArrays.zeros(self.n, sc.total_steps, k, self.lattice.n_actions)
        self.laws = TargetLaws.from_targets(sc.targets)
        #: signal excess of the carrier's noise at a target's sonar at zero loss (dB)
        self.counter_offset = float(sc.target_sonar.signal_excess(sc.carrier.source_level, 0.0))
        #: the belief is the true state (scenarios 1-2; a TMA, if any, still runs)
        self.true_state = sc.state_source == "true"
        steps = range(sc.total_steps + 1)
        self._sin_heading = np.array([math.sin(mission.nominal_heading(t)) for t in steps])
        self._cos_heading = np.array([math.cos(mission.nominal_heading(t)) for t in steps])
        self._target_depth = np.array([t.depth for t in sc.targets], dtype=float)
        self._nominal = np.ascontiguousarray(mission.nominal, dtype=float)
        self._dt = float(sc.time_step)
        self._limits_box = mission.limits.box  # read every step: built once
        self._offsets = np.ascontiguousarray(self.lattice.offsets, dtype=float)
        #: the distances between lattice moves (those of ActionLattice.nearest_feasible)
        self._move_dist = np.stack(
            [np.linalg.norm(self._offsets - o, axis=1) for o in self._offsets]
        )
        self._zero_moves = np.full(self.n, self.lattice.zero_action, dtype=np.int64)
        self._any_move = np.ones((self.n, self.lattice.n_actions), dtype=bool)

    def reset(
        self, rows: np.ndarray, rngs: Sequence[np.random.Generator], each: Observer | None = None
    ) -> Outcome:
        """New episodes in ``rows``, each drawn from its generator; runs the prefix.

        Returns the first decision's outcome; ``each`` receives that of every time, prefix included.
        """
        sc, s = self.scenario, self.state
        rows = np.asarray(rows, dtype=np.int64)
        draws = EpisodeDraws.draw(rngs, sc.total_steps, self.n_targets)
        s.targets[rows] = draws.target_paths(self.laws)
        s.meas_noise[rows] = draws.meas_noise
        s.detect_draws[rows] = draws.detect_draws
        s.carrier[rows] = sc.carrier.position
        s.carrier_prev[rows] = sc.carrier.position
        s.t[rows] = 0
        s.controlled[rows] = 0
        if self.tma is not None:
            self.tma.reset(rows)
        for step in range(sc.prefix_steps + 1):
            if step:  # the prefix: the zero move, whatever the mask
                self._advance(rows, self._zero_moves[: rows.size], self._any_move)
            out = self._observe(rows, None, None)
            if each is not None:
                each(out)
        self._update_masks(rows)
        return out

    def step(self, rows: np.ndarray, requested: np.ndarray) -> Outcome:
        """A decision step of episodes ``rows``: checked actions (n,), infeasible ones replaced."""
        rows = np.ascontiguousarray(rows, dtype=np.int64)
        requested = np.ascontiguousarray(requested, dtype=np.int64)
        applied = self._advance(rows, requested, self.state.mask)
        self.state.controlled[rows] += 1
        out = self._observe(rows, requested, applied)
        self._update_masks(rows)
        return out

    def start_branches(
        self,
        state: BranchState,
        targets: np.ndarray,
        meas_noise: np.ndarray,
        detect_draws: np.ndarray,
    ) -> None:
        """Start every episode (a *branch*) from ``state`` with its own sampled future.

        Each branch's TMA starts from the present estimate with no history
        (:meth:`bot_env.tma.bank.FilterBank.start_from`); the branches then :meth:`step`.

        Parameters
        ----------
        state : BranchState
            The present (the same for all branches).
        targets : np.ndarray, shape (N, R + 1, K, 4)
            Each branch's target states (x, vx, y, vy) at times t0 .. t0 + R (m, m/s); row 0
            is the present state (it is not observed again).
        meas_noise, detect_draws : np.ndarray, shapes (N, R, K, 2), (N, R, K)
            Standard normal bearing and frequency noise, and uniform [0, 1) detection draws, of
            the measurements at t0 + 1 .. t0 + R.

        Raises
        ------
        ConfigError
            For a state outside the mission, or arrays of the wrong shape.
        """
        sc, s, n, k = self.scenario, self.state, self.n, self.n_targets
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
                raise fail(
                    f"Simulator.start_branches: {name}", f"shape {np.shape(arr)}", f"{shape}"
                )
        rows = np.arange(n)
        s.targets[:, t0 : t0 + r + 1] = targets
        s.meas_noise[:, t0 + 1 : t0 + r + 1] = meas_noise
        s.detect_draws[:, t0 + 1 : t0 + r + 1] = detect_draws
        s.carrier[:] = state.carrier_position
        s.carrier_prev[:] = state.carrier_previous
        s.t[:] = t0
        s.controlled[:] = sc.horizon_steps - r
        if self.tma is not None:
            self._start_tracks(state)
        self._update_masks(rows)

    def carrier_velocity(self, rows: np.ndarray) -> np.ndarray:
        """Carrier velocity (m/s, (n, 2)): its last move (at time 0, the course's first) over dt."""
        s = self.state
        rows = np.ascontiguousarray(rows, dtype=np.int64)
        return velocity_rows(rows, s.t, s.carrier, s.carrier_prev, self._nominal[0, :2], self._dt)

    def belief(self, rows: np.ndarray) -> Belief:
        """What the carrier knows of the targets of episodes ``rows`` now (:class:`Belief`).

        The true state with zero covariance (scenarios 1-2), else the TMA's posterior (zeros
        and the identity where there is no track yet); with TMA, also its estimates.
        """
        rows = np.ascontiguousarray(rows, dtype=np.int64)
        n, k = rows.size, self.n_targets
        tma = self.tma
        estimates = None
        if tma is not None:
            estimates = estimates_rows(rows, tma.initialized, tma.mean, tma.cov)
        if self.true_state:
            states = self.state.present_targets(rows)
            mean, cov, known = states, np.zeros((n, k, 4, 4)), np.ones((n, k), dtype=bool)
        else:
            assert estimates is not None  # state_source "tma" requires a tma section
            mean, cov, known = estimates[0], estimates[1], estimates[2]
        if estimates is None:
            return Belief(mean, cov, known)
        return Belief(mean, cov, known, estimates[3], estimates[4], estimates[2])

    def observation(
        self, rows: np.ndarray, belief: Belief | None = None
    ) -> tuple[np.ndarray, list[int]]:
        """Each episode's observation now, float32 (n, obs_dim), and the clipped columns.

        From the belief (:meth:`belief`, or the one given), then the planner features.
        """
        sc, s = self.scenario, self.state
        rows = np.ascontiguousarray(rows, dtype=np.int64)
        b = self.belief(rows) if belief is None else belief
        mean, cov, known = b.mean, b.cov, b.known
        base = observation_rows(
            rows,
            s.t,
            s.controlled,
            sc.horizon_steps,
            s.carrier,
            self.carrier_velocity(rows),
            self._sin_heading,
            self._cos_heading,
            mean,
            cov,
            known,
            self._target_depth,
        )
        if self.features is not None:
            t = s.t[rows]
            feats = self.features.features(s.carrier[rows], t, s.mask[rows], mean, cov, known)
            base = np.concatenate([base, feats], axis=1)
        obs, bad = clip_rows(base, self.observation_space.low, self.observation_space.high)
        # `True in list`: cheaper than ndarray.any() on a handful of columns, every step
        return obs, np.flatnonzero(bad).tolist() if True in bad.tolist() else []

    def decision_keys(self, rows: np.ndarray, belief: Belief | None = None) -> dict[str, Any]:
        """The carrier's own knowledge now (n leading): the decision keys of an env's info."""
        sc, s = self.scenario, self.state
        rows = np.asarray(rows, dtype=np.int64)  # an index array: the keys below are copies
        b = self.belief(rows) if belief is None else belief
        keys: dict[str, Any] = {  # fancy indexing: copies
            "action_mask": s.mask[rows],
            "carrier_position": s.carrier[rows],
            "time_index": s.t[rows],
            "steps_remaining": sc.horizon_steps - s.controlled[rows],
            "detected": s.detected[rows],
            "belief_mean": b.mean,
            "belief_cov": b.cov,
            "belief_known": b.known,
        }
        if b.tma_initialized is not None:
            keys["tma_mean"] = b.tma_mean
            keys["tma_cov"] = b.tma_cov
            keys["tma_initialized"] = b.tma_initialized
        return keys

    def _advance(self, rows: np.ndarray, requested: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """Move the carriers (the nominal course plus the moves applied); the moves applied."""
        s = self.state
        rows = np.ascontiguousarray(rows, dtype=np.int64)
        return advance_rows(
            rows,
            requested,
            mask,
            self._offsets,
            self._move_dist,
            self._nominal,
            s.t,
            s.carrier,
            s.carrier_prev,
        )

    def _update_masks(self, rows: np.ndarray) -> None:
        """The next decision's masks: the feasible moves, the holding fallback, or all (ended)."""
        s, sc = self.state, self.scenario
        rows = np.ascontiguousarray(rows, dtype=np.int64)
        ended = s.controlled[rows] >= sc.horizon_steps
        live = rows
        if True in ended.tolist():  # cheaper than ndarray.any() for the single env's one row
            live = rows[~ended]
            s.mask[rows[ended]] = True
            s.no_feasible_move[rows[ended]] = False
        if not live.size:
            return
        lo, hi = self._limits_box
        mask_rows(
            live, s.carrier, s.t, self._nominal, self._offsets, lo, hi, s.mask, s.no_feasible_move
        )
        for i in live[s.no_feasible_move[live]].tolist():
            s.mask[i] = self.mission.holding_moves(s.carrier[i], int(s.t[i]))

    def _observe(
        self, rows: np.ndarray, requested: np.ndarray | None, applied: np.ndarray | None
    ) -> Outcome:
        """Losses, cost, detections and measurements now; updates the TMA."""
        s, n = self.state, rows.size
        t = s.t[rows]
        packed = self.world.packed_fields()
        if packed is not None:
            cw, cs, factor, cost, finite = losses_rows(rows, s.t, s.carrier, s.targets, *packed)
            if not finite:
                raise FieldLookupError("Simulator: positions must be finite; got NaN or inf")
        else:  # fields on different grids, or no reciprocity: the world's generic path
            carrier = s.carrier[rows]
            cw, cs, cost = self.world.state_losses(carrier, s.targets[rows, t][..., [0, 2]])
            factor = self.scenario.cost.hide(cs)
        se = self.sensor.signal_excess(cw)
        detected = self.sensor.detect(se, s.detect_draws[rows, t])
        s.detected[rows] = detected
        cse = self.counter_offset - cs
        repaired = np.zeros(n, dtype=bool)
        reinitialized = np.zeros((n, self.n_targets), dtype=bool)
        if self.tma is not None:
            self._update_tma(rows, t, s.targets[rows, t], detected, repaired, reinitialized)
        hide = factor if self.scenario.cost.kind == "detect_and_hide" else None
        return Outcome(
            rows=rows,
            cost=cost,
            cw=cw,
            cs=cs,
            hide_factor=hide,
            signal_excess=se,
            counter_signal_excess=cse,
            detected=detected,
            counter_detected=cse > 0.0,
            requested=None if requested is None else requested.copy(),
            applied=None if applied is None else applied.copy(),
            tma_repaired=repaired,
            tma_reinitialized=reinitialized,
        )

    def _update_tma(
        self,
        rows: np.ndarray,
        t: np.ndarray,
        states: np.ndarray,
        detected: np.ndarray,
        repaired: np.ndarray,
        reinitialized: np.ndarray,
    ) -> None:
        """What the carrier hears feeds its TMA: new tracks, then predict/update the others."""
        tma = self.tma
        assert tma is not None
        was = tma.initialized[rows]  # an index array: a copy
        c_xy, c_v = self.state.carrier[rows, :2], self.carrier_velocity(rows)
        if was.all() and t.all():  # every track exists and steps: the usual step
            bearing, freq = self.sensor.measure_rows(
                c_xy, c_v, states, self.state.meas_noise[rows, t]
            )
            k = self.n_targets
            z = np.empty((rows.size * k, 2))
            z[:, 0], z[:, 1] = bearing.ravel(), freq.ravel()
            car = np.repeat(np.concatenate([c_xy, c_v], axis=1), k, axis=0)
            filters = (rows[:, None] * k + np.arange(k)).ravel()
            rep, fired = tma.step(filters, detected.ravel(), z, car)
            repaired |= rep.reshape(-1, k).any(axis=1)
            reinitialized |= fired.reshape(-1, k)
            return
        new = ~was & detected
        stepped = was & (t > 0)[:, None]
        any_new, any_stepped = bool(new.any()), bool(stepped.any())
        if not (any_new or any_stepped):
            return
        noise = self.state.meas_noise[rows, t]
        bearing, freq = self.sensor.measure_rows(c_xy, c_v, states, noise)
        if any_new:
            ii, kk = np.nonzero(new)
            filters = tma.filter_index(rows[ii], kk)
            tma.initialize(filters, c_xy[ii], bearing[ii, kk], freq[ii, kk], t[ii], c_v[ii])
        if any_stepped:
            ii, kk = np.nonzero(stepped)
            z = np.empty((ii.size, 2))
            z[:, 0], z[:, 1] = bearing[ii, kk], freq[ii, kk]
            car = np.empty((ii.size, 4))
            car[:, :2], car[:, 2:] = c_xy[ii], c_v[ii]
            rep, fired = tma.step(rows[ii] * self.n_targets + kk, detected[ii, kk], z, car)
            if rep.any():
                repaired[ii[rep]] = True
            if fired.any():
                reinitialized[ii[fired], kk[fired]] = True

    def _start_tracks(self, state: BranchState) -> None:
        """Every branch's TMA: the present estimates, with no history (``start_from``)."""
        tma = self.tma
        assert tma is not None
        if state.tma_mean is None or state.tma_cov is None or state.tma_initialized is None:
            raise fail("BranchState.tma_mean", None, "the TMA estimates of a TMA scenario")
        envs = np.arange(self.n)
        tma.reset(envs)
        for q in np.flatnonzero(state.tma_initialized).tolist():
            x = np.asarray(state.tma_mean[q], dtype=float)
            p = np.asarray(state.tma_cov[q], dtype=float)
            if not (np.all(np.isfinite(x)) and np.all(np.isfinite(p))):
                raise fail(f"BranchState.tma_mean[{q}]", x.tolist(), "a finite estimate")
            filters = tma.filter_index(envs, np.full(self.n, q))
            n = self.n
            tma.start_from(
                filters, np.tile(x, (n, 1)), np.tile(p, (n, 1, 1)), np.full(n, state.time_index)
            )


__all__ = ["Simulator", "make_filter_bank", "make_sensor"]
