"""What the carrier knows before the episode starts: the :class:`Mission`.

An agent is built from a mission, not from an env: the scenario (the targets' motion law, the
lattice, the limits, the cost), the world's TL fields and the nominal course. None of it is the
truth of an episode: where the targets are is drawn at ``reset`` and reaches an agent only
through the observation and ``info`` (:data:`bot_env.envs.decision_view.DECISION_KEYS`). The env
uses its own mission (``env.unwrapped.mission``): an agent's nominal track, feasible moves and
costs are the env's.
"""

from __future__ import annotations

import numpy as np

from bot_env.models.carrier import ActionLattice, OperatingLimits
from bot_env.models.targets import NCVTargetModel
from bot_env.scenario import Scenario
from bot_env.world import World


class Mission:
    """The scenario's static model, shared by the env and the agents acting in it.

    Parameters
    ----------
    scenario : Scenario
        The validated scenario.
    world : World
        Its TL fields, limits and cost.

    Attributes
    ----------
    lattice, limits, n_targets, horizon_steps, prefix_steps, total_steps
        The scenario's (the limits its world's).
    time_step : float
        Decision step T (s).
    state_estimated : bool
        True when the target state is known only through TMA (scenarios 3-4).
    """

    def __init__(self, scenario: Scenario, world: World) -> None:
        self.scenario = scenario
        self.world = world
        self.lattice: ActionLattice = scenario.carrier.lattice
        self.limits: OperatingLimits = world.limits
        self.n_targets = scenario.n_targets
        self.time_step = scenario.time_step
        self.horizon_steps = scenario.horizon_steps
        self.prefix_steps = scenario.prefix_steps
        self.total_steps = scenario.total_steps
        self.state_estimated = scenario.state_source != "true"
        course = scenario.carrier.course
        self._nominal = course.displacements(self.total_steps, self.time_step)
        self._nominal.setflags(write=False)
        self._headings = np.radians(course.headings(self.total_steps))
        self._headings.setflags(write=False)

    @property
    def target_models(self) -> tuple[NCVTargetModel, ...]:
        """Each target's motion law."""
        return tuple(t.model for t in self.scenario.targets)

    @property
    def nominal(self) -> np.ndarray:
        """Nominal displacement ``d_t`` (m) of every step of the mission, (total_steps, 3)."""
        return self._nominal

    def nominal_displacement(self, t: int) -> np.ndarray:
        """``d_t`` (m, (3,)) of the step from time index ``t``: a copy (past the end, the last)."""
        return self._nominal[min(int(t), self.total_steps - 1)].copy()

    def nominal_heading(self, t: int) -> float:
        """Nominal heading (rad, clockwise from north) at the start of step ``t``."""
        return float(self._headings[min(int(t), self.total_steps - 1)])

    def nominal_offsets(self, t0: int, steps: int) -> np.ndarray:
        """Accumulated nominal displacement from ``t0``, (steps + 1, 3) m: row k sums k steps."""
        out = np.zeros((steps + 1, 3))
        for k in range(steps):
            out[k + 1] = out[k] + self._nominal[min(t0 + k, self.total_steps - 1)]
        return out

    def holding_moves(self, position: np.ndarray, t: int) -> np.ndarray:
        """The moves that end the step at ``t`` closest to the operating limits (bool mask).

        The fallback when no move is feasible (the nominal course pushes the carrier out of
        the area faster than the lattice can hold it back): the moves whose end point
        ``position + d_t + a`` is nearest (Euclidean) to the limits' box, exact ties all kept
        so that the agent still chooses among them.

        Parameters
        ----------
        position : np.ndarray, shape (3,)
            Carrier position (m) at the start of the step.
        t : int
            Time index of the step.

        Returns
        -------
        np.ndarray of bool, shape (n_actions,)
            At least one True.
        """
        ends = position + self._nominal[min(t, self.total_steps - 1)] + self.lattice.offsets
        lo, hi = self.limits.box
        excess = np.maximum(lo - ends, 0.0) + np.maximum(ends - hi, 0.0)
        dist2 = (excess**2).sum(axis=1)
        return dist2 == dist2.min()

    def joint_transition(self) -> np.ndarray:
        """Block-diagonal F of the joint target chain, shape (4 K, 4 K)."""
        k = self.n_targets
        f = np.zeros((4 * k, 4 * k))
        for i, model in enumerate(self.target_models):
            f[4 * i : 4 * i + 4, 4 * i : 4 * i + 4] = model.transition
        return f
