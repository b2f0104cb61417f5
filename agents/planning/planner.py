"""The planner: the paper's quantized-MDP planner (Algorithms 1-4) and its whole-mission modes.

Modes (``PlannerConfig.mode``; presets of :mod:`agents.registry` in brackets; docs/method.md
says what each measured):

``olfc`` (the default) [``mdp``, ``mdp_olfc``]
    Open-loop feedback over the whole mission (:mod:`agents.planning.open_loop`).
``improved`` [``mdp_window``; with ``terminal: open_loop``, ``mdp_terminal``]
    The quantized window DP with cell-averaged stage costs and a one-step lookahead online.
``paper`` [``mdp_paper``]
    Algorithms 3-4 as written: the cost at the grid point in the DP, and the action
    ``a*_t(s_t, w_hat_t)`` of the grid point nearest to the target's state (true in scenarios
    1-2, the TMA mean in 3-4).

Each (re)plan of the quantized modes runs the pieces of docs/method.md's table over the window.
The planner's only target input is the belief of the step's decision view, never the true
target state where the env gives a TMA estimate.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
from typing_extensions import override

from agents.base import Agent, Info, belief
from agents.planning.belief_paths import expected_next_costs
from agents.planning.dp import DPSolution, action_shifts, solve_lattice_dp
from agents.planning.lattice_mdp import (
    PlanningWindow,
    cost_matrix,
    make_window,
    sample_trajectories,
    target_positions,
)
from agents.planning.open_loop import TERMINAL_SAMPLES, solve_open_loop, solve_per_sample
from agents.planning.quantization import quantize_chain, time_to_go_scales
from agents.planning.quantized_chain import QuantizedChain
from agents.planning.quantizer_config import QuantizerConfig
from bot_env.mission import Mission
from bot_env.validation import as_choice, as_float, as_int, check_keys, fail

MODES = ("improved", "paper", "olfc")
TERMINALS = ("none", "open_loop", "qmdp")
DEAD_END_COST = 1e9  # dB: the terminal cost of a window point from which no plan goes on
TMA_WINDOW = 5  # steps per window with an estimated state (paper: 5 x 1 min)
KNOWN_STATE_WINDOW = 20  # improved mode with a known state (measured: docs/method.md)
TMA_REPLAN_EVERY = 1  # improved mode with TMA: receding horizon (measured: docs/method.md)
KNOWN_STATE_REPLAN_EVERY = 5  # improved mode with a known state (measured: docs/method.md)


@dataclass(frozen=True)
class PlannerConfig:
    """Settings of :class:`QuantizedMDPPlanner`.

    Attributes
    ----------
    mode : str
        ``"olfc"`` (default), ``"improved"`` or ``"paper"`` (see the module docstring).
    horizon : int or None
        Steps per planning window; None chooses by scenario and mode (see
        :meth:`QuantizedMDPPlanner.window_horizon`).
    quantizer : QuantizerConfig
        M, NR, CLVQ step, Lloyd passes.
    cell_samples : int
        Samples per cell used to average the stage cost over a cell (improved mode).
    lookahead_samples : int
        Monte Carlo draws of the next target state for the one-step lookahead.
    replan_every : int or None
        Steps between replans. None: when the window is used up (the paper), except in
        improved mode (``TMA_REPLAN_EVERY``, ``KNOWN_STATE_REPLAN_EVERY``: docs/method.md).
    terminal : str
        The window DP's terminal cost ``C_N`` (improved mode): ``"none"`` (zero, the paper),
        ``"open_loop"`` (the open-loop value, docs/method.md) or ``"qmdp"`` (each sampled
        future's clairvoyant cost-to-go, averaged over the futures in each grid cell).
    terminal_samples : int
        Sampled target futures of the open-loop value (``terminal``) and of ``olfc``.
    info_weight : float
        ``olfc`` only (dB per nat, default 0 = off): each first move's expected total cost is
        charged ``info_weight`` times the mean log-determinant of the TMA position covariance
        predicted along its plan (:mod:`agents.planning.information`: the dual effect).
    """

    mode: str = "olfc"
    horizon: int | None = None
    quantizer: QuantizerConfig = field(default_factory=QuantizerConfig)
    cell_samples: int = 16
    lookahead_samples: int = 256
    replan_every: int | None = None
    terminal: str = "none"
    terminal_samples: int = TERMINAL_SAMPLES
    info_weight: float = 0.0

    def __post_init__(self) -> None:
        as_choice(self.mode, "planner.mode", MODES)
        as_choice(self.terminal, "planner.terminal", TERMINALS)
        if self.terminal != "none" and self.mode != "improved":
            raise fail("planner.terminal", self.terminal, "'none' unless mode is 'improved'")
        as_float(self.info_weight, "planner.info_weight", ge=0, le=1e3, unit="dB per nat")
        if self.info_weight > 0 and self.mode != "olfc":
            raise fail("planner.info_weight", self.info_weight, "0 unless mode is 'olfc'")

    @classmethod
    def from_dict(cls, spec: Any, field: str = "planner") -> PlannerConfig:
        """Build from a mapping (``planner:`` options); unknown keys and bad values raise."""
        d = check_keys(spec, field, optional=list(cls.__dataclass_fields__))
        mode = as_choice(d.get("mode", "olfc"), f"{field}.mode", MODES)
        terminal = as_choice(d.get("terminal", "none"), f"{field}.terminal", TERMINALS)
        if terminal != "none" and mode != "improved":
            raise fail(f"{field}.terminal", terminal, "'none' unless mode is 'improved'")
        return cls(
            mode=mode,
            horizon=None
            if d.get("horizon") is None
            else as_int(d["horizon"], f"{field}.horizon", ge=1),
            quantizer=QuantizerConfig.from_dict(d.get("quantizer", {}), f"{field}.quantizer"),
            cell_samples=as_int(d.get("cell_samples", 16), f"{field}.cell_samples", ge=1),
            lookahead_samples=as_int(
                d.get("lookahead_samples", 256), f"{field}.lookahead_samples", ge=1
            ),
            replan_every=None
            if d.get("replan_every") is None
            else as_int(d["replan_every"], f"{field}.replan_every", ge=1),
            terminal=terminal,
            terminal_samples=as_int(
                d.get("terminal_samples", TERMINAL_SAMPLES), f"{field}.terminal_samples", ge=1
            ),
            info_weight=as_float(
                d.get("info_weight", 0.0), f"{field}.info_weight", ge=0, le=1e3, unit="dB per nat"
            ),
        )


@dataclass
class Plan:
    """One window's MDP and its solution."""

    window: PlanningWindow
    chain: QuantizedChain
    solution: DPSolution
    forecast: float  # the DP's expected mean stage cost over the window, from the start state
    timings: dict[str, float]  # wall time (s) of each phase: quantize, costs, dp


class QuantizedMDPPlanner(Agent):
    """The paper's planner (see the module docstring).

    Parameters
    ----------
    env : gym.Env or Mission
        The env it acts in, or its mission.
    seed : int
        Seed of the planner's simulations (same seed, same decisions).
    config : PlannerConfig or dict, optional
    """

    name = "mdp"

    def __init__(
        self,
        env: gym.Env | Mission,
        seed: int = 0,
        config: PlannerConfig | dict | None = None,
    ) -> None:
        super().__init__(env, seed)
        if isinstance(config, dict):
            config = PlannerConfig.from_dict(config)
        self.config = config or PlannerConfig()
        if self.config.mode == "paper":
            self.name = "mdp_paper"
        self.plan: Plan | None = None
        self._k = 0
        self.forecasts: list[float] = []

    # ----------------------------------------------------------------- episode
    @override
    def reset(self, observation: np.ndarray, info: Info) -> None:
        super().reset(observation, info)
        self.plan = None
        self._k = 0
        self.forecasts = []

    def window_horizon(self, steps_remaining: int) -> int:
        """Steps of the next window (never past the mission's end).

        By default: with TMA 5 steps (the paper's horizon splitting); with a known state the
        whole mission in paper mode, ``KNOWN_STATE_WINDOW`` steps in improved mode.
        """
        h = self.config.horizon
        if h is None:
            if self.mission.state_estimated:
                h = TMA_WINDOW
            elif self.config.mode == "paper":
                h = steps_remaining
            else:
                h = KNOWN_STATE_WINDOW
        return max(1, min(h, steps_remaining))

    def replan_every(self) -> int | None:
        """Steps between replans (None: when the window is used up); see PlannerConfig."""
        every = self.config.replan_every
        if every is None and self.config.mode == "improved":
            every = TMA_REPLAN_EVERY if self.mission.state_estimated else KNOWN_STATE_REPLAN_EVERY
        return every

    @override
    def act(self, observation: np.ndarray, info: Info) -> int:
        if self.config.mode == "olfc":
            return self.nearest_feasible(self._act_olfc(info), info)
        every = self.replan_every()
        if (
            self.plan is None
            or self._k >= self.plan.window.horizon
            or (every is not None and self._k >= every)
        ):
            self.replan(info)
        k = self._k
        self._k += 1
        if self.config.mode == "paper":
            action = self._act_paper(k, info)
        else:
            action = self._act_lookahead(k, info)
        return self.nearest_feasible(action, info)

    # ------------------------------------------------------------------ planning
    def replan(self, info: Info) -> Plan:
        """Quantize the target chain over the next window and solve its DP."""
        t0 = time.perf_counter()
        mission, cfg = self.mission, self.config
        horizon = self.window_horizon(int(info["steps_remaining"]))
        window = make_window(mission, info["carrier_position"], int(info["time_index"]), horizon)
        mean, cov, _ = belief(info)
        samples = sample_trajectories(mission, mean, cov, horizon, cfg.quantizer.n_runs, self.rng)
        scales = time_to_go_scales(horizon, mission.time_step, mission.n_targets)
        chain = quantize_chain(
            samples,
            cfg.quantizer,
            scales=scales,
            transition_matrix=mission.joint_transition(),
            seed=int(self.rng.integers(2**31)),
        )
        t1 = time.perf_counter()
        costs = [self._stage_cost(window, chain, k + 1) for k in range(horizon)]
        t_costs = time.perf_counter()
        terminal = self._terminal_cost(info, window, chain)
        t2 = time.perf_counter()
        solution = solve_lattice_dp(
            costs,
            chain.transitions,
            window.half_width,
            feasible=window.feasible[1:],
            opt="min",
            terminal_cost=terminal,
        )
        t3 = time.perf_counter()
        i0 = int(chain.nearest(0, mean.reshape(-1)))
        steps = horizon if terminal is None else int(info["steps_remaining"])
        forecast = solution.value(0, (0, 0, 0), i0) / steps
        timings = dict(quantize=t1 - t0, costs=t_costs - t1, terminal=t2 - t_costs, dp=t3 - t2)
        self.plan = Plan(window, chain, solution, forecast, timings)
        self.forecasts.append(forecast)
        self._k = 0
        self.replan_times.append(time.perf_counter() - t0)
        return self.plan

    def _terminal_cost(
        self, info: Info, window: PlanningWindow, chain: QuantizedChain
    ) -> np.ndarray | None:
        """``C_N`` on the window's last box (B_N + (M_N,)), or None (zero) (see ``terminal``).

        The open-loop value is the same for every grid point: it ignores what will be learnt.
        """
        steps = int(info["steps_remaining"])
        if self.config.terminal == "none" or window.horizon >= steps:
            return None
        mean, cov, _ = belief(info)
        futures = sample_trajectories(
            self.mission, mean, cov, steps, self.config.terminal_samples, self.rng
        )
        position, t0, h = info["carrier_position"], int(info["time_index"]), window.horizon
        m = chain.grids[h].shape[0]
        if self.config.terminal == "open_loop":
            value = solve_open_loop(self.mission, position, t0, futures).values(h)
            # points of the last box with no feasible continuation: a cost no plan takes
            value = np.where(np.isfinite(value), value, DEAD_END_COST)
            return np.repeat(value[..., None], m, axis=-1)
        # qmdp: each future's clairvoyant value, averaged over the futures of each cell
        per = solve_per_sample(self.mission, position, t0, futures).solution.values[h]
        per = np.where(np.isfinite(per), per, DEAD_END_COST)  # B_N + (S,)
        cells = np.asarray(chain.nearest(h, futures[:, h]))  # (S,)
        counts = np.bincount(cells, minlength=m)
        sums = per @ (cells[:, None] == np.arange(m)[None, :]).astype(float)  # B_N + (M,)
        overall = per.mean(axis=-1, keepdims=True)
        return np.where(counts > 0, sums / np.maximum(counts, 1), overall)

    def _act_olfc(self, info: Info) -> int:
        """Open-loop feedback: the first move of the best open-loop plan to the mission's end."""
        t0 = time.perf_counter()
        steps = int(info["steps_remaining"])
        mean, cov, _ = belief(info)
        futures = sample_trajectories(
            self.mission, mean, cov, steps, self.config.terminal_samples, self.rng
        )
        ol = solve_open_loop(
            self.mission, info["carrier_position"], int(info["time_index"]), futures
        )
        self.forecasts.append(ol.expected_cost / steps)
        if self.config.info_weight > 0:  # the belief-aware option: charge each plan its doubt
            from agents.planning.information import predicted_uncertainty
            from agents.planning.rollout import follow_policy

            actions = self.feasible_actions(info)
            q = ol.solution.q_values(0, (0, 0, 0), 0)[actions]
            doubt = predicted_uncertainty(self.mission, info, follow_policy(ol, actions))
            self.replan_times.append(time.perf_counter() - t0)
            return int(actions[np.argmin(q + self.config.info_weight * doubt)])
        self.replan_times.append(time.perf_counter() - t0)
        return ol.plan()[0]

    def _stage_cost(self, window: PlanningWindow, chain: QuantizedChain, k: int) -> np.ndarray:
        """c_k(m, j) on box k: at the grid points (paper) or averaged over cells (improved).

        Only feasible lattice points are evaluated (the others are left at 0); a cell without
        samples gets the cost at its grid point.
        """
        mission = self.mission
        feasible = window.feasible[k].reshape(-1)
        positions = window.positions[k][feasible]
        grid = chain.grids[k]
        m = grid.shape[0]
        out = np.zeros((feasible.size, m))
        if self.config.mode == "paper":
            out[feasible] = cost_matrix(mission, positions, grid)
            return out.reshape((*window.feasible[k].shape, m))
        keep, kept_cells = _kept_samples(chain.cell_of_sample[:, k], m, self.config.cell_samples)
        xy = target_positions(chain.samples[keep, k], mission.n_targets)
        sums = mission.world.pair_cost_group_sums(positions, xy, kept_cells, m)
        counts = np.bincount(kept_cells, minlength=m).astype(float)
        averaged = sums / np.maximum(counts, 1.0)
        empty = counts == 0
        if empty.any():  # no sample fell in these cells: the cost at their grid point
            averaged[:, empty] = cost_matrix(mission, positions, grid[empty])
        out[feasible] = averaged
        return out.reshape((*window.feasible[k].shape, m))

    # ------------------------------------------------------------------ online
    def _act_paper(self, k: int, info: Info) -> int:
        plan = self.plan
        assert plan is not None
        mean, _, _ = belief(info)
        i = int(plan.chain.nearest(k, mean.reshape(-1)))
        n = plan.window.lattice_index(k, info["carrier_position"])
        return plan.solution.action(k, n, i)

    def _act_lookahead(self, k: int, info: Info) -> int:
        plan = self.plan
        assert plan is not None
        actions = self.feasible_actions(info)
        n_samples = self.config.lookahead_samples
        total, nxt = expected_next_costs(self.mission, info, actions, n_samples, self.rng)
        # J_{k+1} inside the window; at its last step, the terminal cost (zero without one)
        last = plan.window.horizon if self.config.terminal != "none" else plan.window.horizon - 1
        if k + 1 <= last:
            j = np.asarray(plan.chain.nearest(k + 1, nxt))  # (S,)
            n = np.array(plan.window.lattice_index(k, info["carrier_position"]))
            m = n + action_shifts(plan.window.half_width)[actions]  # (A, 3) box k+1 indices
            hw = np.array(plan.window.half_width)
            idx = m + (k + 1) * hw  # non-negative array indices into box k+1
            values = plan.solution.values[k + 1]
            future = values[idx[:, 0][:, None], idx[:, 1][:, None], idx[:, 2][:, None], j[None, :]]
            total = total + future.mean(axis=1)
        return int(actions[np.argmin(total)])


def _kept_samples(cells: np.ndarray, m: int, per_cell: int) -> tuple[np.ndarray, np.ndarray]:
    """The first ``per_cell`` samples of each of the ``m`` cells (stable by cell), their cells."""
    order = np.argsort(cells, kind="stable")
    sorted_cells = cells[order]
    first = np.searchsorted(sorted_cells, np.arange(m))
    rank = np.arange(order.size) - first[sorted_cells]
    keep = order[rank < per_cell]
    return keep, cells[keep]
