"""The bearings-only tracking environment: one episode of the simulation core behind ``Env``."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from typing_extensions import override

from bot_env.acoustics.cache import FieldCache
from bot_env.envs.decision_view import DecisionView, decision_view
from bot_env.envs.info import batched_info, single_info
from bot_env.mission import Mission
from bot_env.record import EpisodeRecord, EpisodeRecorder
from bot_env.scenario import Scenario, load_scenario
from bot_env.sim.core import Simulator
from bot_env.sim.features import check_observation_features
from bot_env.sim.observation import observation_space
from bot_env.sim.state import Belief, Outcome
from bot_env.world import World

ROW = np.zeros(1, dtype=np.int64)  # the single env is row 0 of its simulator


def load_mission(
    scenario: str | Path | dict[str, Any] | Scenario,
    overrides: dict[str, Any],
    field_cache: FieldCache | bool | None = None,
) -> Mission:
    """The mission of a scenario name, YAML path, mapping or built Scenario (with overrides)."""
    if isinstance(scenario, Scenario):
        if overrides:
            raise ValueError("overrides: not allowed with an already-built Scenario")
        sc = scenario
    else:
        sc = load_scenario(scenario, overrides)
    return Mission(sc, World(sc, cache=field_cache))


class BOTEnv(gym.Env):
    """Trajectory control of a submarine that tracks targets by passive sonar.

    ## Description

    A submarine (the *carrier*) hears targets through passive sonar: every decision step
    (``time_step``, 60 s) it measures a bearing and the Doppler-shifted frequency of each
    detected target's tonal. It adds a move from a lattice ``A = {(i1 D1, i2 D2, i3 D3)}`` to
    its nominal course, so as to hear the targets well (low transmission loss ``C^W``, from
    PyRAM fields of a real ocean) and, in scenario 4, to stay hard to hear (high ``C^S``).
    Targets move by the nearly-constant-velocity model; in scenarios 3-4 their state is known
    only through an onboard UKF (TMA). The problem of Zhang, de Saporta, Dufour, Laneuville &
    Negre, *Quantization and stochastic control of trajectories of underwater vehicle in
    bearings-only tracking*.

    ## Action Space

    ``Discrete(n)``: index into the lattice (``lattice.index_to_offset(k)`` gives the move in
    m; ``n // 2`` is no move). Feasible moves keep the carrier inside the depth limits and the
    area: ``info["action_mask"]`` and :meth:`action_masks` give them for the next decision.
    An infeasible action is replaced by the nearest feasible move, flagged in
    ``info["action_replaced"]`` and warned about once.

    No feasible move (the nominal course pushes the carrier out faster than the lattice can
    hold it back): the env never raises, it holds course with the moves that end the step
    closest to the limits (:meth:`bot_env.mission.Mission.holding_moves`), sets
    ``info["no_feasible_move"]`` and warns once per episode.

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

    With ``observation_features="planner"``, ``n_actions`` more entries: entry ``4 + 9 K + a``
    is the expected stage cost (dB / 100, bounds [0, 5]) of the next step after sending ``a``
    (:mod:`bot_env.sim.features`); the rest of the episode is the same, bit for bit.

    ## Info

    The *decision keys* (``bot_env.envs.decision_view.DECISION_KEYS``: the carrier's own
    knowledge; with TMA ``tma_mean`` (K, 5) is x, vx, y, vy and the rest frequency f0 in Hz) and
    the scoring keys (``cost``, ``cost_terms``, ... from the truth, as the reward); the true
    target states only through ``env.privileged()`` (docs/method.md, "The seam").

    ## Rewards

    ``reward = -reward_scale * cost`` with the stage cost in dB evaluated after the move
    (``reward_scale`` 0.01 by default, so a step costs about -0.8); the raw cost is
    ``info["cost"]`` and its named terms ``info["cost_terms"]``.

    ## Starting State

    The carrier starts at ``carrier.position``; each target at a draw from
    ``N(initial_mean, initial_cov)``. A filtering-only prefix (``prefix_steps``, scenarios 3-4)
    runs inside ``reset``. All randomness of the episode is drawn at ``reset`` from
    ``self.np_random``: the seed fixes the episode whatever the actions.

    ## Episode End

    After ``horizon_steps`` controlled steps ``terminated`` is True. The env never truncates
    (the registered ids add no ``TimeLimit``, so an overridden ``horizon_steps`` is honoured).

    ## Arguments

    ``BOTEnv(scenario="scenario1", render_mode=None, field_cache=None,
    observation_features=None, **overrides)``: a shipped scenario name or a YAML path, with
    ``overrides`` deep-merged into it (``gym.make("bot_env/Scenario3-v0", horizon_steps=10)``).

    ## Version History

    * v0: initial version.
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
        self.mission = load_mission(scenario, overrides, field_cache)
        self.scenario = self.mission.scenario
        self.world = self.mission.world
        self.render_mode = render_mode
        self.lattice = self.scenario.carrier.lattice
        self.n_targets = self.scenario.n_targets
        self.sim = Simulator(self.mission, 1, self.observation_features)
        self.sensor = self.sim.sensor
        self.action_space = gym.spaces.Discrete(self.lattice.n_actions)
        self.observation_space = self.sim.observation_space
        self._warned_clip = False
        self._warned_infeasible = False
        self._warned_no_move = False  # per episode
        self._started = False
        self._recorder: EpisodeRecorder | None = None
        self._view: DecisionView | None = None  # the latest step's, copied when it is made

    @override
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self._recorder = EpisodeRecorder(self.scenario, seed)
        self._warned_no_move = False
        out = self.sim.reset(ROW, [self.np_random], each=self._record)
        self._started = True
        return self._reply(out, self.sim.belief(ROW))

    @override
    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if not self._started:
            raise RuntimeError("step() called before reset()")
        sim = self.sim
        if sim.state.controlled[0] >= self.scenario.horizon_steps:
            raise RuntimeError("step() called after the episode terminated; call reset()")
        out = sim.step(ROW, np.array([self._action_index(action)]))
        belief = sim.belief(ROW)
        self._record(out, belief)
        if out.replaced[0] and not self._warned_infeasible:
            requested, applied = int(out.requested[0]), int(out.applied[0])  # type: ignore[index]
            warnings.warn(
                f"BOTEnv: action {requested} "
                f"(move {self.lattice.offsets[requested].tolist()} m) "
                f"is infeasible; applying the nearest feasible move {applied} instead "
                "(flagged in info['action_replaced']; this warning is shown once per env)",
                RuntimeWarning,
                stacklevel=2,
            )
            self._warned_infeasible = True
        terminated = bool(sim.state.controlled[0] >= self.scenario.horizon_steps)
        obs, info = self._reply(out, belief)
        reward = -self.scenario.reward_scale * info["cost"]
        return obs, float(reward), terminated, False, info

    def action_masks(self) -> np.ndarray:
        """Feasible actions (bool, (n_actions,)) for the next decision (a copy; MaskablePPO's)."""
        return self.sim.state.mask[0].copy()

    def decision_view(self) -> DecisionView:
        """The latest decision keys and observation (:mod:`bot_env.envs.decision_view`)."""
        if self._view is None:
            raise RuntimeError("decision_view() called before reset()")
        return self._view

    @property
    def tma(self) -> Any:
        """The onboard TMA, a :class:`~bot_env.tma.bank.FilterBank` of one episode (or None)."""
        return self.sim.tma

    def privileged(self) -> PrivilegedAccess:
        """PRIVILEGED: the episode's truth, for the clairvoyant oracle and the scoring only."""
        return PrivilegedAccess(self._truth)

    @override
    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        from bot_env.render.episode import render_frame

        return render_frame(self.privileged().episode_record(), self.world)

    def _truth(self) -> tuple[np.ndarray, EpisodeRecorder]:
        """The true target states (N + 1, K, 4) (a view) and the record (privileged)."""
        if self._recorder is None:
            raise RuntimeError("privileged(): call reset() first")
        return self.sim.state.targets[0], self._recorder

    def _reply(self, out: Outcome, belief: Belief) -> tuple[np.ndarray, dict[str, Any]]:
        """The observation and info after ``out``; warns once per episode without a move."""
        info = single_info(batched_info(self.sim, out, belief))
        if info["no_feasible_move"] and not self._warned_no_move:
            position = self.sim.state.carrier[0]
            warnings.warn(
                f"BOTEnv: no feasible move at time index {info['time_index']} (carrier at "
                f"{position.tolist()} m): the nominal course leaves the operating limits; "
                "holding course with the moves that stay closest to them (info['action_mask'], "
                "info['no_feasible_move']; warned once per episode)",
                RuntimeWarning,
                stacklevel=3,
            )
            self._warned_no_move = True
        obs, bad = self.sim.observation(ROW, belief)
        if bad and not self._warned_clip:
            warnings.warn(
                "BOTEnv: observation outside its documented bounds (a diverged estimate?) "
                f"at indices {bad}; clipped to the bounds (info keeps the raw values; warned "
                "once per env)",
                RuntimeWarning,
                stacklevel=3,
            )
            self._warned_clip = True
        self._view = decision_view(info, obs[0])
        return obs[0], info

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

    def _record(self, out: Outcome, belief: Belief | None = None) -> None:
        """Append the episode's present time to its record (copies: the caller owns ``info``)."""
        assert self._recorder is not None
        s = self.sim.state
        if belief is None:
            belief = self.sim.belief(ROW)
        tma_mean = None if belief.tma_mean is None else belief.tma_mean[0].copy()
        tma_cov = None if belief.tma_cov is None else belief.tma_cov[0].copy()
        self._recorder.append(
            time_s=float(s.t[0] * self.scenario.time_step),
            controlled=out.requested is not None,
            carrier=s.carrier[0].copy(),
            targets=s.targets[0, s.t[0]].copy(),
            cost=float(out.cost[0]),
            cw=out.cw[0].copy(),
            cs=out.cs[0].copy(),
            detected=out.detected[0].copy(),
            counter_detected=out.counter_detected[0].copy(),
            tma_mean=tma_mean,
            tma_cov=tma_cov,
            requested_action=-1 if out.requested is None else int(out.requested[0]),
            applied_action=-1 if out.applied is None else int(out.applied[0]),
            tma_repaired=bool(out.tma_repaired[0]),
            tma_reinitialized=out.tma_reinitialized[0].copy(),
        )


class PrivilegedAccess:
    """PRIVILEGED: an env's truth (see :meth:`BOTEnv.privileged`).

    ``truth()`` returns the episode's true target states (N + 1, K, 4) and its recorder.
    """

    def __init__(self, truth: Callable[[], tuple[np.ndarray, EpisodeRecorder]]) -> None:
        self._truth = truth

    def target_trajectories(self) -> np.ndarray:
        """The episode's true target states, past and future, shape (N + 1, K, 4) (a copy).

        Row ``t`` is the state at time ``t * time_step`` from the start (prefix included); the
        present is ``info["time_index"]``.
        """
        return self._truth()[0].copy()

    def episode_record(self) -> EpisodeRecord:
        """The episode so far (truth included), as an :class:`~bot_env.record.EpisodeRecord`."""
        return self._truth()[1].record()


__all__ = ["BOTEnv", "PrivilegedAccess", "load_mission", "observation_space"]
