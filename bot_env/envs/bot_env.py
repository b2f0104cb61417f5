"""The bearings-only tracking environment."""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from typing_extensions import override

from bot_env.acoustics.cache import FieldCache
from bot_env.envs.decision_view import DecisionView, decision_view
from bot_env.envs.features import check_observation_features, feature_bounds, make_features
from bot_env.mission import Mission
from bot_env.models.sensor import PassiveSonarSensor
from bot_env.record import EpisodeRecord, EpisodeRecorder
from bot_env.scenario import Scenario, load_scenario
from bot_env.world import World

# Observation bounds (see the class docstring): generous physical limits, so that a policy's
# input is always inside its space. Positions in km, velocities in m/s, log10 std in log10(m).
CARRIER_LOW = np.array([0.0, -1.0, -1.0, 0.0])
CARRIER_HIGH = np.array([11.0, 1.0, 1.0, 1.0])
TARGET_LOW = np.array([-1000.0, -1000.0, -200.0, -200.0, 0.0, 0.0, 0.0, -1.0, 0.0])
TARGET_HIGH = np.array([1000.0, 1000.0, 200.0, 200.0, 11.0, 8.0, 8.0, 1.0, 1.0])


def observation_space(
    n_targets: int, observation_features: str | None = None, n_actions: int = 0
) -> spaces.Box:
    """The observation space of an env with ``n_targets`` targets (see :class:`BOTEnv`).

    With ``observation_features="planner"`` the ``n_actions`` planner features follow
    (:mod:`bot_env.envs.features`), each in ``[PLANNER_LOW, PLANNER_HIGH]``.
    """
    f_low, f_high = feature_bounds(observation_features, n_actions)
    low = np.concatenate([CARRIER_LOW, np.tile(TARGET_LOW, n_targets), f_low])
    high = np.concatenate([CARRIER_HIGH, np.tile(TARGET_HIGH, n_targets), f_high])
    return spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)


class NoFeasibleMove(RuntimeError):
    """An action mask without any move (never raised: the env holds course instead)."""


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

    No feasible move. Loading checks that the nominal course (every move zero) stays inside
    the area for the whole mission, so on the nominal track the zero move is always
    feasible. The carrier's own moves may still take it where the nominal course pushes it
    out faster than the lattice can hold it back (moves east along the area's east edge, then
    a scripted turn to the east), or a hand-built :class:`~bot_env.scenario.Scenario` may skip
    the check. The env then never raises: it holds course. The mask in
    ``info["action_mask"]`` (and :meth:`action_masks`) holds the moves that end the step
    closest to the operating limits (:meth:`bot_env.mission.Mission.holding_moves`; all exact
    ties, so with a depth-only lattice every depth in the depth band),
    ``info["no_feasible_move"]`` is True, and a ``RuntimeWarning``
    is shown once per episode. A move outside that mask is replaced by the nearest one in it,
    as any infeasible action is. ``info["no_feasible_move"]`` is False otherwise.

    An action must be an integer index (a Python or NumPy integer, or an integer-valued
    number or one-element array): ``2.7`` or ``True`` is an error, never truncated.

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

    With ``observation_features="planner"`` the observation has ``n_actions`` more entries,
    ``4 + 9 K + a`` for action ``a``: the expected stage cost (dB / 100, bounds [0, 5]) of the
    next step after sending ``a`` (the nearest feasible move if ``a`` is masked), under the
    present belief, averaged over 16 fixed draws of the next target state
    (:mod:`bot_env.envs.features`). The first ``4 + 9 K`` entries, the rewards and the
    episode's random stream are those of the default observation, bit for bit.

    ## Info

    The *decision keys* (``bot_env.envs.decision_view.DECISION_KEYS``) are the carrier's own
    knowledge: ``action_mask`` (a copy), ``carrier_position``, ``time_index``,
    ``steps_remaining``, ``detected``, the belief ``belief_mean`` (K, 4), ``belief_cov``
    (K, 4, 4), ``belief_known`` (K,) and, with TMA, ``tma_mean`` (K, 5: x, vx, y, vy and the
    tonal's rest frequency f0 in Hz), ``tma_cov``, ``tma_initialized``. The scoring keys -
    ``cost``, ``cost_terms``, ``signal_excess``, ``counter_signal_excess``,
    ``counter_detected`` - come from the true state, as the reward does. The true target
    states themselves are never in ``info``: ``env.privileged()`` gives them (the clairvoyant
    oracle's bound and the evaluation's scores use it; no fair agent may).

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
    is True (the remaining-time observation reaches 0). The env never truncates, and the
    registered ids add no ``TimeLimit``, so an overridden ``horizon_steps`` is honoured.

    ## Arguments

    ``BOTEnv(scenario="scenario1", render_mode=None, field_cache=None,
    observation_features=None, **overrides)``: ``scenario`` is a shipped name or a YAML path;
    ``overrides`` are deep-merged into it
    (``gym.make("bot_env/Scenario3-v0", horizon_steps=10, cost={"kind": "detect_and_hide"})``);
    ``observation_features`` is None (the observation above) or ``"planner"`` (the planner
    features appended: ``gym.make(id, observation_features="planner")``).

    ## Version History

    * v0: initial version (no ``TimeLimit`` since the house refactor: the env always
      terminated itself; the true target states left ``info`` for ``env.privileged()``).
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 4}  # noqa: RUF012

    def __init__(
        self,
        scenario: str | Path | dict[str, Any] | Scenario = "scenario1",
        render_mode: str | None = None,
        field_cache: FieldCache | bool | None = None,
        observation_features: str | None = None,
        **overrides: Any,
    ) -> None:
        self.observation_features = check_observation_features(observation_features)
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
        self.mission = Mission(self.scenario, self.world)
        sc = self.scenario
        self.lattice = sc.carrier.lattice
        self.n_targets = sc.n_targets
        self.action_space = spaces.Discrete(self.lattice.n_actions)
        self._obs_box = observation_space(
            self.n_targets, self.observation_features, self.lattice.n_actions
        )
        self._features = make_features(self.observation_features, self.mission)
        self.observation_space = self._obs_box
        self.sensor = PassiveSonarSensor(
            sc.sonar.equation,
            source_levels=np.array([t.source_level for t in sc.targets]),
            tonal_frequencies=np.array([t.tonal_frequency for t in sc.targets]),
            bearing_std_deg=sc.sonar.bearing_std_deg,
            frequency_std_hz=sc.sonar.frequency_std_hz,
            require_detection=sc.sonar.require_detection,
        )
        self._cse_offset = float(sc.target_sonar.signal_excess(sc.carrier.source_level, 0.0))
        self._warned_clip = False
        self._warned_infeasible = False
        self._warned_no_move = False  # per episode
        self._no_feasible_move = False  # the present mask is the holding-course fallback
        self._mask = np.ones(self.lattice.n_actions, dtype=bool)
        self._t = 0
        self._controlled = 0
        self._bank = self._make_bank()
        self._recorder: EpisodeRecorder | None = None
        self._view: DecisionView | None = None

    # ------------------------------------------------------------------ API
    @override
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
        if self._bank is not None:
            self._bank.reset([0])
        self._recorder = EpisodeRecorder(sc, seed)
        self._warned_no_move = False
        info = self._observe(requested=None, applied=None)
        for _ in range(sc.prefix_steps):
            self._advance(np.zeros(3))
            info = self._observe(requested=None, applied=None)
        self._mask = self._compute_mask()
        info["action_mask"] = self._mask.copy()
        info["no_feasible_move"] = self._no_feasible_move
        return self._viewed(self._observation(), info)

    @override
    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._recorder is None:
            raise RuntimeError("step() called before reset()")
        if self._controlled >= self.scenario.horizon_steps:
            raise RuntimeError("step() called after the episode terminated; call reset()")
        requested = self._action_index(action)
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
        if terminated:
            self._mask, self._no_feasible_move = np.ones_like(mask), False
        else:
            self._mask = self._compute_mask()
        info["action_mask"] = self._mask.copy()
        info["no_feasible_move"] = self._no_feasible_move
        reward = -self.scenario.reward_scale * info["cost"]
        obs, info = self._viewed(self._observation(), info)
        return obs, float(reward), terminated, False, info

    def action_masks(self) -> np.ndarray:
        """Feasible actions (bool, shape (n_actions,)) for the next decision (a copy).

        sb3-contrib's MaskablePPO convention.
        """
        return self._mask.copy()

    @property
    def tma(self) -> Any:
        """The onboard TMA, a :class:`~bot_env.tma.bank.FilterBank` of one episode (or None).

        None without TMA. The carrier's own estimate, not the truth.
        """
        return self._bank

    def privileged(self) -> PrivilegedAccess:
        """PRIVILEGED: the episode's truth, for bounds and scores, never for a fair decision.

        The one way to the true target states: the clairvoyant oracle (which bounds what any
        causal policy can achieve) plans on them, and the evaluation scores an episode with
        its record after it ran. No other agent calls it (``tests/agents/test_seam.py``).
        """
        return PrivilegedAccess(self)

    def decision_view(self) -> DecisionView:
        """What the carrier knows now: the decision keys of the latest ``info`` and its observation.

        The agent-env seam for loops that pass no ``info`` (SB3's ``evaluate_policy``): a
        model-based agent reaches it through wrappers (``env.get_wrapper_attr``) and SB3's
        vector envs (``env_method("decision_view")``); see :mod:`bot_env.envs.decision_view`.
        Read-only copies, the raw observation under ``"observation"``.
        """
        if self._view is None:
            raise RuntimeError("decision_view() called before reset()")
        return self._view

    @override
    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        from bot_env.render.episode import render_frame

        return render_frame(self.privileged().episode_record(), self.world)

    # ------------------------------------------------------------ internals
    def _viewed(self, obs: np.ndarray, info: dict[str, Any]) -> tuple[np.ndarray, dict]:
        """Keep the decision view of this step (:meth:`decision_view`), return obs and info."""
        self._view = decision_view(info, obs)
        return obs, info

    def _action_index(self, action: Any) -> int:
        """``action`` as an index in [0, n_actions), or ValueError naming the allowed values."""
        n = self.lattice.n_actions
        allowed = f"an integer in [0, {n - 1}] (a Python/NumPy integer or a one-element array)"
        a = np.asarray(action)
        if a.size != 1 or a.dtype.kind not in "iuf":
            raise ValueError(f"action: got {action!r}; allowed: {allowed}")
        value = a.reshape(()).item()
        if isinstance(value, float) and not value.is_integer():
            raise ValueError(f"action: got {action!r}; allowed: {allowed}, not truncated")
        index = int(value)
        if not 0 <= index < n:
            raise ValueError(f"action: got {action!r}; allowed: {allowed}")
        return index

    def _compute_mask(self) -> np.ndarray:
        """The next decision's mask: the feasible moves, or the holding-course fallback."""
        position = self._carrier[self._t]
        mask, self._no_feasible_move = self.mission.decision_mask(position, self._t)
        if self._no_feasible_move and not self._warned_no_move:
            warnings.warn(
                f"BOTEnv: no feasible move at time index {self._t} (carrier at "
                f"{position.tolist()} m): the nominal course leaves the operating limits; "
                "holding course with the moves that stay closest to them (info['action_mask'], "
                "info['no_feasible_move']; warned once per episode)",
                RuntimeWarning,
                stacklevel=3,
            )
            self._warned_no_move = True
        return mask

    def _belief(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """What the carrier knows of the targets now.

        Mean (K, 4), covariance (K, 4, 4) and has-estimate (K,).

        With ``state_source: true`` (scenarios 1-2) the true state with zero covariance; with
        ``tma`` (scenarios 3-4) the onboard filter's posterior (zeros and the identity where
        there is no estimate yet), never the truth.
        """
        k = self.n_targets
        if self.scenario.state_source == "true":
            return self._targets[self._t].copy(), np.zeros((k, 4, 4)), np.ones(k, dtype=bool)
        assert self._bank is not None  # state_source "tma" requires a tma section
        known = self._bank.initialized[0].copy()
        mean = np.where(known[:, None], self._bank.mean[0, :, :4], 0.0)
        eye = np.broadcast_to(np.eye(4), (k, 4, 4))
        cov = np.where(known[:, None, None], self._bank.cov[0, :, :4, :4], eye)
        return mean, cov, known

    def _make_bank(self) -> Any:
        """The onboard TMA (a filter bank of one episode), or None without TMA."""
        sc = self.scenario
        if sc.tma is None:
            return None
        from bot_env.tma import FilterBank, TargetLaw

        return FilterBank(
            sc.tma,
            sc.time_step,
            [t.model.sigma_eps for t in sc.targets],
            1,
            [TargetLaw.from_target(t) for t in sc.targets],
        )

    def _nearest_feasible(self, requested: int, mask: np.ndarray) -> int:
        applied = self.lattice.nearest_feasible(requested, mask)
        if applied is None:  # pragma: no cover - the mask always has a move (holding_moves)
            raise NoFeasibleMove("BOTEnv: no move in the action mask")
        return applied

    def _advance(self, move: np.ndarray) -> None:
        t = self._t
        self._carrier[t + 1] = self._carrier[t] + self.mission.nominal[t] + move
        self._t = t + 1

    def _carrier_velocity(self, t: int) -> np.ndarray:
        if t == 0:
            return self.mission.nominal[0, :2] / self.scenario.time_step
        return (self._carrier[t, :2] - self._carrier[t - 1, :2]) / self.scenario.time_step

    def _observe(self, requested: int | None, applied: int | None) -> dict[str, Any]:
        """Losses, costs, detections and measurements at the present time; updates the TMA."""
        sc, t = self.scenario, self._t
        carrier = self._carrier[t]
        states = self._targets[t]
        cw, cs = self.world.point_losses(carrier, states[:, [0, 2]])
        cost = self.world.point_cost(cw, cs)
        cw_a, cs_a = np.array(cw), np.array(cs)
        c_xy, c_v = carrier[:2], self._carrier_velocity(t)
        if self._bank is not None:  # what the carrier hears feeds its TMA
            se, detected, measurements = self.sensor.observe(
                c_xy, c_v, states, cw_a, self._meas_noise[t], self._detect_draws[t]
            )
        else:  # the state is known: only the detections are scored
            se = self.sensor.signal_excess(cw_a)
            detected, measurements = self.sensor.detect(se, self._detect_draws[t]), []
        cse = self._cse_offset - cs_a
        counter = cse > 0.0
        repaired, reinitialized = self._update_tma(measurements, c_xy, c_v, t)
        terms: dict[str, Any] = {"C_W": cw_a, "C_S": cs_a}
        if sc.cost.kind == "detect_and_hide":
            terms["hide_factor"] = sc.cost.hide(cs_a)
        mean, cov, known = self._belief()
        info = {
            "time_s": t * sc.time_step,
            "time_index": t,
            "step": self._controlled,
            "steps_remaining": sc.horizon_steps - self._controlled,
            "cost": cost,
            "cost_terms": terms,
            "carrier_position": carrier.copy(),
            "belief_mean": mean,
            "belief_cov": cov,
            "belief_known": known,
            "signal_excess": se,
            "counter_signal_excess": cse,
            "detected": detected,
            "counter_detected": counter,
            "action_replaced": requested is not None and requested != applied,
            "requested_action": requested,
            "applied_action": applied,
        }
        if self._bank is not None:
            bank = self._bank
            init = bank.initialized[0].copy()
            info["tma_mean"] = np.where(init[:, None], bank.mean[0], np.nan)
            info["tma_cov"] = np.where(init[:, None, None], bank.cov[0], np.nan)
            info["tma_initialized"] = init
            info["tma_repaired"] = repaired
            info["tma_reinitialized"] = bool(reinitialized.any())
            info["tma_reinitializations"] = bank.reinitializations[0].copy()
        self._record(info, states, reinitialized)
        return info

    def _update_tma(
        self, measurements: list, c_xy: np.ndarray, c_v: np.ndarray, t: int
    ) -> tuple[bool, np.ndarray]:
        """Step the trackers; (any covariance repaired, per target: track re-initialised)."""
        bank = self._bank
        reinitialized = np.zeros(self.n_targets, dtype=bool)
        if bank is None:
            return False, reinitialized
        detected = np.array([z is not None for z in measurements])
        z = np.array([(m.bearing, m.frequency) if m else (0.0, 0.0) for m in measurements])
        was = bank.initialized[0].copy()
        new = np.flatnonzero(~was & detected)
        if new.size:
            n = new.size
            bank.initialize(
                new,
                np.tile(c_xy, (n, 1)),
                z[new, 0],
                z[new, 1],
                np.full(n, t),
                np.tile(c_v, (n, 1)),
            )
        stepped = np.flatnonzero(was) if t > 0 else np.zeros(0, dtype=np.int64)
        if not stepped.size:
            return False, reinitialized
        carrier = np.tile(np.concatenate([c_xy, c_v]), (stepped.size, 1))
        rep, reinitialized[stepped] = bank.step(stepped, detected[stepped], z[stepped], carrier)
        return bool(rep.any()), reinitialized

    def _observation(self) -> np.ndarray:
        sc, t = self.scenario, self._t
        carrier = self._carrier[t]
        heading = self.mission.nominal_heading(t)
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
                assert self._bank is not None
                if not self._bank.initialized[0, i]:
                    values += [0.0, 0.0, 0.0, 0.0, depth_km, 0.0, 0.0, 0.0, 0.0]
                    continue
                s = self._bank.mean[0, i]
                cov = self._bank.cov[0, i]
                sx, sy = math.sqrt(max(cov[0, 0], 1.0)), math.sqrt(max(cov[2, 2], 1.0))
                rho = min(1.0, max(-1.0, cov[0, 2] / (sx * sy)))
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
        if self._features is not None:  # after the mask of this decision is set
            mean, cov, known = self._belief()
            feats = self._features.features(
                carrier[None], np.array([t]), self._mask[None], mean[None], cov[None], known[None]
            )
            values += feats[0].tolist()
        obs = np.array(values, dtype=np.float32)
        low, high = self._obs_box.low, self._obs_box.high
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

    def _record(self, info: dict[str, Any], states: np.ndarray, reinitialized: np.ndarray) -> None:
        assert self._recorder is not None
        # copies: the caller owns the arrays of the info it is given (it may write into them)
        tma_mean, tma_cov = info.get("tma_mean"), info.get("tma_cov")
        self._recorder.append(
            time_s=info["time_s"],
            controlled=info["requested_action"] is not None,
            carrier=info["carrier_position"].copy(),
            targets=states.copy(),
            cost=info["cost"],
            cw=info["cost_terms"]["C_W"].copy(),
            cs=info["cost_terms"]["C_S"].copy(),
            detected=info["detected"].copy(),
            counter_detected=info["counter_detected"].copy(),
            tma_mean=None if tma_mean is None else tma_mean.copy(),
            tma_cov=None if tma_cov is None else tma_cov.copy(),
            requested_action=-1 if info["requested_action"] is None else info["requested_action"],
            applied_action=-1 if info["applied_action"] is None else info["applied_action"],
            tma_repaired=bool(info.get("tma_repaired", False)),
            tma_reinitialized=reinitialized.copy(),
        )


class PrivilegedAccess:
    """PRIVILEGED: an env's truth (see :meth:`BOTEnv.privileged`).

    Parameters
    ----------
    env : BOTEnv
        The env whose truth is read.
    """

    def __init__(self, env: BOTEnv) -> None:
        self._env = env

    def target_trajectories(self) -> np.ndarray:
        """The episode's true target states, past and future, shape (N + 1, K, 4).

        Row ``t`` is the state at time ``t * time_step`` from the start (prefix included); the
        present is ``info["time_index"]``.
        """
        if self._env._recorder is None:
            raise RuntimeError("privileged(): call reset() first")
        return self._env._targets.copy()

    def episode_record(self) -> EpisodeRecord:
        """The episode so far (truth included), as an :class:`~bot_env.record.EpisodeRecord`."""
        if self._env._recorder is None:
            raise RuntimeError("privileged(): call reset() first")
        return self._env._recorder.record()
