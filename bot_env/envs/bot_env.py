"""The bearings-only tracking environment."""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from bot_env.acoustics.cache import FieldCache
from bot_env.models.geometry import (
    NOMINAL_SOUND_SPEED,
    bearing,
    doppler_frequency,
    range_rate,
    wrap_angle,
)
from bot_env.scenario import Scenario, load_scenario
from bot_env.world import World

CARRIER_OBS = 4
TARGET_OBS = 9
# Observation bounds (see the class docstring): generous physical limits, so that a policy's
# input is always inside its space. Positions in km, velocities in m/s, log10 std in log10(m).
CARRIER_LOW = np.array([0.0, -1.0, -1.0, 0.0])
CARRIER_HIGH = np.array([11.0, 1.0, 1.0, 1.0])
TARGET_LOW = np.array([-1000.0, -1000.0, -200.0, -200.0, 0.0, 0.0, 0.0, -1.0, 0.0])
TARGET_HIGH = np.array([1000.0, 1000.0, 200.0, 200.0, 11.0, 8.0, 8.0, 1.0, 1.0])


class BOTEnv(gym.Env):
    """Trajectory control of a submarine that tracks targets by passive sonar.

    ## Description

    A submarine (the *carrier*) hears one or more targets through passive sonar: every
    decision step (``time_step``, 60 s) it measures, for each target it detects, a bearing and
    the Doppler-shifted frequency of the target's tonal. It chooses a move from a lattice
    ``A = {(i1 D1, i2 D2, i3 D3)}`` added to the displacement of its nominal course, so as to
    hear the targets well (low transmission loss ``C^W`` from target to carrier) and, in
    scenario 4, to stay hard to hear (high loss ``C^S`` from carrier to target). Losses come
    from PyRAM parabolic-equation fields of a real ocean (``bot_env.acoustics``). Targets move
    by the nearly-constant-velocity model of the paper; in scenarios 3-4 their state is known
    only through an onboard UKF (target motion analysis, TMA). This is the problem of Zhang,
    de Saporta, Dufour, Laneuville & Negre, *Quantization and stochastic control of
    trajectories of underwater vehicle in bearings-only tracking*.

    ## Action Space

    ``Discrete(n)``: index into the lattice (``lattice.index_to_offset(k)`` gives the move in
    m; index ``n // 2`` is no move). Feasible moves keep the carrier below the surface margin,
    above the sea floor less the bottom margin and the maximum operating depth, and inside the
    area: ``info["action_mask"]`` and :meth:`action_masks` give them for the next decision.
    An infeasible action is replaced by the nearest feasible move, flagged in
    ``info["action_replaced"]`` and warned about once.

    ## Observation Space

    ``Box(low, high, (4 + 9 K,), float32)`` for K targets (bounds in the last column; an
    observation outside them, e.g. from a diverged estimate, is clipped with a warning):

    | index        | observation                                       | unit     | bounds     |
    |--------------|---------------------------------------------------|----------|------------|
    | 0            | carrier depth                                     | km       | [0, 11]    |
    | 1, 2         | sin, cos of the nominal heading of the next step  | -        | [-1, 1]    |
    | 3            | fraction of controlled steps remaining (1 -> 0)   | -        | [0, 1]     |
    | 4 + 9k + 0,1 | target k minus carrier, x (east) and y (north)    | km       | +-1000     |
    | 4 + 9k + 2,3 | target k velocity minus carrier velocity, x and y | m/s      | +-200      |
    | 4 + 9k + 4   | target k depth                                    | km       | [0, 11]    |
    | 4 + 9k + 5,6 | log10 of the std of the target's x and y estimate | log10(m) | [0, 8]     |
    | 4 + 9k + 7   | correlation of the x and y estimates              | -        | [-1, 1]    |
    | 4 + 9k + 8   | 1 if the target has an estimate (TMA initialised) | -        | [0, 1]     |

    With ``state_source: true`` (scenarios 1-2) the target entries are the true state (std
    1 m, correlation 0); with ``tma`` (scenarios 3-4) they are the TMA mean and covariance.
    ``info`` holds the raw values for evaluation: true target states, TMA mean/covariance,
    signal excess both ways, detection and counter-detection flags, cost terms.

    ## Rewards

    ``reward = -reward_scale * cost`` with the stage cost in dB evaluated after the move
    (``reward_scale`` 0.01 by default, so a step costs about -0.8); the raw cost is
    ``info["cost"]`` and its named terms ``info["cost_terms"]``.

    ## Starting State

    The carrier starts at ``carrier.position``; each target at a draw from
    ``N(initial_mean, initial_cov)``. In scenarios with ``prefix_steps`` (scenario 3-4: 22
    min of filtering only, with two scripted turns), that prefix runs inside ``reset``, so
    the first decision is the first controllable step. All randomness of the episode (target
    noise, measurement noise, detection draws) is drawn at ``reset`` from ``self.np_random``:
    the seed fixes the episode whatever the actions.

    ## Episode End

    The mission lasts ``horizon_steps`` controlled steps; after the last one ``terminated``
    is True (the remaining-time observation reaches 0). The env never truncates; registered
    ids add ``TimeLimit(max_episode_steps = horizon_steps)``, which also flags that last step
    as truncated; terminated takes precedence (stable-baselines3 sets
    ``TimeLimit.truncated = truncated and not terminated``), so no value is bootstrapped.

    ## Arguments

    ``BOTEnv(scenario="scenario1", render_mode=None, field_cache=None, **overrides)``:
    ``scenario`` is a shipped name or a YAML path; ``overrides`` are deep-merged into it
    (``gym.make("bot_env/Scenario3-v0", horizon_steps=10, cost={"kind": "detect_and_hide"})``).

    ## Version History

    * v0: initial version.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(
        self,
        scenario: str | Path | dict[str, Any] | Scenario = "scenario1",
        render_mode: str | None = None,
        field_cache: FieldCache | bool | None = None,
        **overrides: Any,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode: got {render_mode!r}; allowed: "
                f"{self.metadata['render_modes']} or None"
            )
        if isinstance(scenario, Scenario):
            if overrides:
                raise ValueError("overrides: not allowed with an already-built Scenario")
            self.scenario = scenario
        else:
            self.scenario = load_scenario(scenario, overrides)
        self.render_mode = render_mode
        self.world = World(self.scenario, cache=field_cache)
        sc = self.scenario
        self.lattice = sc.carrier.lattice
        self.n_targets = sc.n_targets
        self.action_space = spaces.Discrete(self.lattice.n_actions)
        low = np.concatenate([CARRIER_LOW, np.tile(TARGET_LOW, self.n_targets)]).astype(np.float32)
        high = np.concatenate([CARRIER_HIGH, np.tile(TARGET_HIGH, self.n_targets)]).astype(
            np.float32
        )
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self._warned_clip = False
        self._nominal = sc.carrier.course.displacements(sc.total_steps, sc.time_step)
        self._headings = np.radians(sc.carrier.course.headings(sc.total_steps))
        self._bearing_std = math.radians(sc.sonar.bearing_std_deg)
        self._warned_infeasible = False
        # SE = SL - TL - (NL - DI) - DT: everything but TL is fixed per scenario
        eq, teq = sc.sonar.equation, sc.target_sonar
        self._se_offset = np.array(
            [float(eq.signal_excess(t.source_level, 0.0)) for t in sc.targets]
        )
        self._cse_offset = float(teq.signal_excess(sc.carrier.source_level, 0.0))
        self._mask = np.ones(self.lattice.n_actions, dtype=bool)
        self._t = 0
        self._trackers: list[Any] = []

    # ------------------------------------------------------------------ API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        sc = self.scenario
        rng = self.np_random
        k, n = self.n_targets, sc.total_steps
        w0 = np.empty((k, 4))
        for i, tgt in enumerate(sc.targets):
            vals, vecs = np.linalg.eigh(tgt.initial_cov)
            w0[i] = tgt.initial_mean + vecs @ (
                np.sqrt(np.clip(vals, 0, None)) * rng.standard_normal(4)
            )
        eps = rng.standard_normal((n, k, 2))
        self._meas_noise = rng.standard_normal((n + 1, k, 2))
        self._detect_draws = rng.random((n + 1, k))
        self._targets = np.empty((n + 1, k, 4))
        for i, tgt in enumerate(sc.targets):
            self._targets[:, i, :] = tgt.model.simulate(w0[i], eps[:, i, :])
        self._carrier = np.empty((n + 1, 3))
        self._carrier[0] = sc.carrier.position
        self._t = 0
        self._controlled = 0
        self._trackers = self._make_trackers()
        self.history: dict[str, list[Any]] = {key: [] for key in HISTORY_KEYS}
        info = self._observe(requested=None, applied=None)
        for _ in range(sc.prefix_steps):
            self._advance(np.zeros(3))
            info = self._observe(requested=None, applied=None)
        self._mask = self._compute_mask()
        info["action_mask"] = self._mask
        return self._observation(), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._controlled >= self.scenario.horizon_steps:
            raise RuntimeError("step() called after the episode terminated; call reset()")
        requested = int(action)
        if not 0 <= requested < self.lattice.n_actions:
            raise ValueError(
                f"action: got {action!r}; allowed: an integer in [0, {self.lattice.n_actions - 1}]"
            )
        mask = self._mask
        applied = requested
        if not mask[requested]:
            applied = self._nearest_feasible(requested, mask)
            if not self._warned_infeasible:
                warnings.warn(
                    f"BOTEnv: action {requested} "
                    f"(move {self.lattice.offsets[requested].tolist()} m) "
                    f"is infeasible; applying the nearest feasible move {applied} instead "
                    "(flagged in info['action_replaced']; this warning is shown once per env)",
                    RuntimeWarning,
                    stacklevel=2,
                )
                self._warned_infeasible = True
        self._advance(self.lattice.offsets[applied])
        self._controlled += 1
        info = self._observe(requested=requested, applied=applied)
        terminated = self._controlled >= self.scenario.horizon_steps
        self._mask = self._compute_mask() if not terminated else np.ones_like(mask)
        info["action_mask"] = self._mask
        reward = -self.scenario.reward_scale * info["cost"]
        return self._observation(), float(reward), terminated, False, info

    def action_masks(self) -> np.ndarray:
        """Feasible actions (bool, shape (n_actions,)) for the next decision (sb3-contrib's
        MaskablePPO convention)."""
        return self._mask.copy()

    def _compute_mask(self) -> np.ndarray:
        t = min(self._t, self.scenario.total_steps - 1)
        return self.world.action_mask(self._carrier[self._t], self._nominal[t])

    def privileged_target_trajectories(self) -> np.ndarray:
        """PRIVILEGED: the episode's true target states, past and future, shape (N+1, K, 4).

        Row ``t`` is the state at time ``t * time_step`` from the start (prefix included);
        ``self.current_time_index`` is the present. Only for the clairvoyant oracle baseline,
        which bounds what any causal policy can achieve; no fair agent may call it.
        """
        return self._targets.copy()

    def observation(self) -> np.ndarray:
        """The present observation (the one the last ``reset``/``step`` returned)."""
        return self._observation()

    def target_belief(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """What the carrier knows of the targets now: mean, covariance, has-estimate.

        With ``state_source: true`` (scenarios 1-2) the true state with zero covariance; with
        ``tma`` (scenarios 3-4) the onboard filter's posterior, never the truth. This is the
        only target information a fair agent may use.

        Returns
        -------
        mean : np.ndarray, shape (K, 4)
            (x, vx, y, vy) in m and m/s (zeros where there is no estimate yet).
        cov : np.ndarray, shape (K, 4, 4)
            Covariance of that state (identity where there is no estimate yet).
        known : np.ndarray of bool, shape (K,)
            Whether each target has an estimate.
        """
        k = self.n_targets
        if self.scenario.state_source == "true":
            return self._targets[self._t].copy(), np.zeros((k, 4, 4)), np.ones(k, dtype=bool)
        mean = np.zeros((k, 4))
        cov = np.broadcast_to(np.eye(4), (k, 4, 4)).copy()
        known = np.zeros(k, dtype=bool)
        for i, tracker in enumerate(self._trackers):
            if tracker.initialized:
                mean[i] = tracker.mean[:4]
                cov[i] = tracker.cov[:4, :4]
                known[i] = True
        return mean, cov, known

    @property
    def steps_remaining(self) -> int:
        """Controlled steps left before the episode terminates."""
        return self.scenario.horizon_steps - self._controlled

    @property
    def current_time_index(self) -> int:
        """Index of the present time in the episode's time grid (prefix included)."""
        return self._t

    @property
    def carrier_position(self) -> np.ndarray:
        """The carrier's position now (m, shape (3,))."""
        return self._carrier[self._t].copy()

    def nominal_displacement(self, t: int | None = None) -> np.ndarray:
        """The nominal course displacement ``d_t`` (m, (3,)) of the step starting at time ``t``."""
        t = self._t if t is None else t
        return self._nominal[min(t, self.scenario.total_steps - 1)].copy()

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        from bot_env.render.episode import render_frame

        return render_frame(self)

    # ------------------------------------------------------------ internals
    def _make_trackers(self) -> list[Any]:
        if self.scenario.tma is None:
            return []
        from bot_env.tma import TargetTracker

        return [
            TargetTracker(self.scenario.tma, self.scenario.time_step) for _ in range(self.n_targets)
        ]

    def _nearest_feasible(self, requested: int, mask: np.ndarray) -> int:
        offsets = self.lattice.offsets
        d = np.linalg.norm(offsets - offsets[requested], axis=1)
        d[~mask] = np.inf
        if not np.isfinite(d).any():
            raise RuntimeError("BOTEnv: no feasible action from the current position")
        return int(np.argmin(d))

    def _advance(self, move: np.ndarray) -> None:
        t = self._t
        self._carrier[t + 1] = self._carrier[t] + self._nominal[t] + move
        self._t = t + 1

    def _carrier_velocity(self, t: int) -> np.ndarray:
        if t == 0:
            return self._nominal[0, :2] / self.scenario.time_step
        return (self._carrier[t, :2] - self._carrier[t - 1, :2]) / self.scenario.time_step

    def _observe(self, requested: int | None, applied: int | None) -> dict[str, Any]:
        """Losses, costs, detections and measurements at the present time; updates the TMA."""
        sc, t = self.scenario, self._t
        carrier = self._carrier[t]
        states = self._targets[t]
        cw, cs = self.world.point_losses(carrier, states[:, [0, 2]])
        cost = self.world.point_cost(cw, cs)
        cw_a, cs_a = np.array(cw), np.array(cs)
        se = self._se_offset - cw_a
        cse = self._cse_offset - cs_a
        detected = self._detected(sc.sonar.equation, se, t)
        counter = cse > 0.0
        repaired = self._update_tma(detected, t)
        terms: dict[str, Any] = {"C_W": cw_a, "C_S": cs_a}
        if sc.cost.kind == "detect_and_hide":
            terms["hide_factor"] = sc.cost.hide(cs_a)
        info = {
            "time_s": t * sc.time_step,
            "step": self._controlled,
            "cost": cost,
            "cost_terms": terms,
            "carrier_position": carrier.copy(),
            "true_target_states": states.copy(),
            "signal_excess": se,
            "counter_signal_excess": cse,
            "detected": detected,
            "counter_detected": counter,
            "action_replaced": requested is not None and requested != applied,
            "requested_action": requested,
            "applied_action": applied,
        }
        if self._trackers:
            info["tma_mean"] = np.array(
                [tr.mean if tr.initialized else np.full(5, np.nan) for tr in self._trackers]
            )
            info["tma_cov"] = np.array(
                [tr.cov if tr.initialized else np.full((5, 5), np.nan) for tr in self._trackers]
            )
            info["tma_initialized"] = np.array([tr.initialized for tr in self._trackers])
            info["tma_repaired"] = repaired
        self._record(info)
        return info

    def _detected(self, equation: Any, se: np.ndarray, t: int) -> np.ndarray:
        if not self.scenario.sonar.require_detection:
            return np.ones(self.n_targets, dtype=bool)
        if equation.se_sigma_db == 0.0:
            return se > 0.0
        return self._detect_draws[t] < equation.detection_probability(se)

    def _update_tma(self, detected: np.ndarray, t: int) -> bool:
        if not self._trackers:
            return False
        sc = self.scenario
        c_xy = self._carrier[t, :2]
        c_v = self._carrier_velocity(t)
        repaired = False
        for i, tracker in enumerate(self._trackers):
            z = None
            if detected[i]:
                tgt = sc.targets[i]
                w = self._targets[t, i]
                b = float(bearing(c_xy, w[[0, 2]])) + self._bearing_std * self._meas_noise[t, i, 0]
                rdot = float(range_rate(c_xy, c_v, w[[0, 2]], w[[1, 3]]))
                f = float(doppler_frequency(tgt.tonal_frequency, rdot, NOMINAL_SOUND_SPEED))
                f += sc.sonar.frequency_std_hz * self._meas_noise[t, i, 1]
                z = (float(wrap_angle(b)), f)
            if not tracker.initialized:
                if z is not None:
                    tracker.initialize(c_xy, z[0], z[1])
            elif t > 0:
                tracker.step(z, c_xy, c_v)
                repaired |= bool(tracker.last_step_repaired)
        return repaired

    def _observation(self) -> np.ndarray:
        sc, t = self.scenario, self._t
        carrier = self._carrier[t]
        heading = self._headings[min(t, sc.total_steps - 1)]
        c_v = self._carrier_velocity(t)
        values = [
            carrier[2] / 1000.0,
            math.sin(heading),
            math.cos(heading),
            (sc.horizon_steps - self._controlled) / sc.horizon_steps,
        ]
        true_state = sc.state_source == "true"
        for i, target in enumerate(sc.targets):
            depth_km = target.depth / 1000.0
            if true_state:
                s = self._targets[t, i]
                sx = sy = 1.0
                rho = 0.0
            else:
                tracker = self._trackers[i]
                if not tracker.initialized:
                    values += [0.0, 0.0, 0.0, 0.0, depth_km, 0.0, 0.0, 0.0, 0.0]
                    continue
                s = tracker.mean
                cov = tracker.position_cov
                sx, sy = math.sqrt(max(cov[0, 0], 1.0)), math.sqrt(max(cov[1, 1], 1.0))
                rho = min(1.0, max(-1.0, cov[0, 1] / (sx * sy)))
            values += [
                (s[0] - carrier[0]) / 1000.0,
                (s[2] - carrier[1]) / 1000.0,
                s[1] - c_v[0],
                s[3] - c_v[1],
                depth_km,
                math.log10(sx),
                math.log10(sy),
                rho,
                1.0,
            ]
        obs = np.array(values, dtype=np.float32)
        low, high = self.observation_space.low, self.observation_space.high
        clipped = np.clip(obs, low, high)
        if not np.array_equal(clipped, obs):
            if not self._warned_clip:
                warnings.warn(
                    "BOTEnv: observation outside its documented bounds (a diverged estimate?) "
                    f"at indices {np.flatnonzero(clipped != obs).tolist()}; clipped to the "
                    "bounds (info keeps the raw values; warned once per env)",
                    RuntimeWarning,
                    stacklevel=3,
                )
                self._warned_clip = True
            obs = clipped
        return obs

    def _record(self, info: dict[str, Any]) -> None:
        h = self.history
        h["time_s"].append(info["time_s"])
        h["controlled"].append(info["requested_action"] is not None)
        h["carrier"].append(info["carrier_position"])
        h["targets"].append(info["true_target_states"])
        h["cost"].append(info["cost"])
        h["C_W"].append(info["cost_terms"]["C_W"])
        h["C_S"].append(info["cost_terms"]["C_S"])
        h["detected"].append(info["detected"])
        h["counter_detected"].append(info["counter_detected"])
        h["tma_mean"].append(info.get("tma_mean"))
        h["tma_cov"].append(info.get("tma_cov"))


HISTORY_KEYS = (
    "time_s",
    "controlled",
    "carrier",
    "targets",
    "cost",
    "C_W",
    "C_S",
    "detected",
    "counter_detected",
    "tma_mean",
    "tma_cov",
)
