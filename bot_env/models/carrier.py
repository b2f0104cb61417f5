"""The carrier: nominal course with scripted manoeuvres, the control lattice, feasibility.

The carrier moves deterministically, ``s_{t+1} = s_t + d_t + a_t`` (paper section III.B with
the nominal displacement ``d_t`` of its course added): ``d_t`` comes from the nominal speed and
heading (which scripted turns change), ``a_t`` is chosen from the lattice
``A = {(i1 D1, i2 D2, i3 D3) : i_j in [-L_j, L_j]}``. Positions are (x east, y north, z down) m.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import njit

from bot_env.validation import ConfigError, as_float, as_int, check_keys, fail

#: tolerance (m) of the operating limits: a position this far outside still counts as inside
LIMIT_TOLERANCE_M = 1e-6
#: largest lattice spacing (m) per axis (east, north, depth): 100 km horizontally (a carrier at
#: its top speed of 25 m/s covers 90 km in the longest time step, 1 h), 11 km in depth (the
#: deepest ocean). Every move, and its velocity over the shortest time step, stays finite
MAX_LATTICE_STEP_M = (1e5, 1e5, 11_000.0)


@njit(cache=True, inline="always")
def inside_limits(x, y, z, lo, hi):
    """The one feasibility rule: ``lo - eps <= (x, y, z) <= hi + eps`` (``lo``, ``hi``: (3,))."""
    eps = LIMIT_TOLERANCE_M  # a global: a compile-time constant to numba
    return (
        lo[2] - eps <= z <= hi[2] + eps
        and lo[0] - eps <= x <= hi[0] + eps
        and lo[1] - eps <= y <= hi[1] + eps
    )


@njit(cache=True)
def _inside_all(points, lo, hi):
    out = np.empty(points.shape[0], dtype=np.bool_)
    for i in range(points.shape[0]):
        out[i] = inside_limits(points[i, 0], points[i, 1], points[i, 2], lo, hi)
    return out


@dataclass(frozen=True)
class Manoeuvre:
    """A scripted turn: ``turn_rate_deg_per_step`` during ``duration_steps`` from ``start_step``.

    Positive rates turn right (clockwise seen from above).
    """

    start_step: int
    duration_steps: int
    turn_rate_deg_per_step: float

    @classmethod
    def from_dict(cls, spec: Any, field: str) -> Manoeuvre:
        """Build from one ``manoeuvres`` entry, validated."""
        d = check_keys(
            spec, field, required=["start_step", "duration_steps", "turn_rate_deg_per_step"]
        )
        return cls(
            start_step=as_int(d["start_step"], f"{field}.start_step", ge=0),
            duration_steps=as_int(d["duration_steps"], f"{field}.duration_steps", ge=1),
            turn_rate_deg_per_step=as_float(
                d["turn_rate_deg_per_step"], f"{field}.turn_rate_deg_per_step", ge=-180, le=180
            ),
        )


@dataclass(frozen=True)
class NominalCourse:
    """Speed, initial heading and scripted turns of the carrier.

    Attributes
    ----------
    speed : float
        Nominal speed (m/s).
    heading_deg : float
        Initial heading (deg clockwise from north).
    manoeuvres : tuple of Manoeuvre
        Scripted turns, by decision step.
    """

    speed: float
    heading_deg: float
    manoeuvres: tuple[Manoeuvre, ...] = ()

    def turn_rate(self, step: int) -> float:
        """Turn rate (deg/step) during step ``step`` (from t = step to step + 1)."""
        return sum(
            m.turn_rate_deg_per_step
            for m in self.manoeuvres
            if m.start_step <= step < m.start_step + m.duration_steps
        )

    def headings(self, steps: int) -> np.ndarray:
        """Heading (deg) at the start of each step 0..steps, shape (steps + 1,)."""
        rates = np.array([self.turn_rate(t) for t in range(steps)])
        return self.heading_deg + np.concatenate([[0.0], np.cumsum(rates)])

    def displacements(self, steps: int, dt: float) -> np.ndarray:
        """Nominal displacement ``d_t`` (m) of each step, shape (steps, 3), z = 0.

        During a turn the carrier follows the arc's chord: the mean heading of the step.
        """
        h = self.headings(steps)
        mid = np.radians(0.5 * (h[:-1] + h[1:]))
        rates = np.radians(np.diff(h))
        # chord of an arc of length speed*dt turning by `rate`: 2 R sin(rate/2), R = L / rate
        arc = self.speed * dt
        chord = np.where(np.abs(rates) > 1e-12, arc * np.sinc(rates / (2 * np.pi)), arc)
        out = np.zeros((steps, 3))
        out[:, 0] = chord * np.sin(mid)
        out[:, 1] = chord * np.cos(mid)
        return out


@dataclass(frozen=True)
class ActionLattice:
    """The control set ``A`` and its index <-> offset mapping.

    Action index ``k`` enumerates ``(i1, i2, i3)`` in C order over ``[-L1, L1] x [-L2, L2] x
    [-L3, L3]``; the zero move has index ``n // 2``.

    Attributes
    ----------
    step : tuple of 3 float
        Lattice spacing (D1, D2, D3) in m.
    half_width : tuple of 3 int
        Control ranges (L1, L2, L3).
    """

    step: tuple[float, float, float]
    half_width: tuple[int, int, int]
    _offsets: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        spans = zip(self.step, self.half_width, strict=True)
        axes = [[i * step for i in range(-hw, hw + 1)] for step, hw in spans]
        offsets = np.array(list(itertools.product(*axes)), dtype=float)  # C order
        offsets.setflags(write=False)
        object.__setattr__(self, "_offsets", offsets)

    @classmethod
    def from_dict(cls, spec: Any, field: str = "carrier.lattice") -> ActionLattice:
        """Build from a ``lattice:`` mapping (``step``, ``half_width``), validated."""
        d = check_keys(spec, field, required=["step", "half_width"])
        step, hw = d["step"], d["half_width"]
        if not isinstance(step, (list, tuple)) or len(step) != 3:
            raise fail(f"{field}.step", step, "three spacings [dx, dy, dz] in m")
        if not isinstance(hw, (list, tuple)) or len(hw) != 3:
            raise fail(f"{field}.half_width", hw, "three integers [L1, L2, L3]")
        steps = tuple(
            as_float(s, f"{field}.step[{i}]", ge=0, le=MAX_LATTICE_STEP_M[i], unit="m")
            for i, s in enumerate(step)
        )
        hws = tuple(as_int(h, f"{field}.half_width[{i}]", ge=0, le=10) for i, h in enumerate(hw))
        for i in range(3):
            if hws[i] > 0 and steps[i] == 0:
                raise ConfigError(
                    f"{field}: axis {i} has half_width {hws[i]} but step 0; allowed: a positive "
                    "step where half_width > 0"
                )
        return cls(step=steps, half_width=hws)  # type: ignore[arg-type]

    @property
    def offsets(self) -> np.ndarray:
        """All moves, shape (n_actions, 3), m (read-only)."""
        return self._offsets

    @property
    def n_actions(self) -> int:
        """Number of lattice moves."""
        return self._offsets.shape[0]

    @property
    def zero_action(self) -> int:
        """Index of the move (0, 0, 0)."""
        return self.n_actions // 2

    def nearest_feasible(self, action: int | None, mask: np.ndarray) -> int | None:
        """``action`` if ``mask`` allows it, else the allowed move nearest to it (Euclidean, m).

        Parameters
        ----------
        action : int or None
            An action index; None (or a negative index) stands for the zero move.
        mask : np.ndarray of bool, shape (n_actions,)
            Feasible moves.

        Returns
        -------
        int or None
            The action to apply (ties go to the lowest index); None if no move is feasible.
        """
        if action is not None and action >= 0 and mask[action]:
            return int(action)
        ref = self._offsets[action] if action is not None and action >= 0 else np.zeros(3)
        d = np.linalg.norm(self._offsets - ref, axis=1)
        d[~mask] = np.inf
        if not np.isfinite(d).any():
            return None
        return int(np.argmin(d))

    def index_to_offset(self, index: int) -> np.ndarray:
        """The move (m, shape (3,)) of an action index."""
        if not 0 <= int(index) < self.n_actions:
            raise fail("action", index, f"an integer in [0, {self.n_actions - 1}]")
        return self._offsets[int(index)].copy()

    def offset_to_index(self, offset: np.ndarray) -> int:
        """The action index of a move (m); it must be a lattice point."""
        o = np.asarray(offset, dtype=float)
        hit = np.flatnonzero(np.all(np.isclose(self._offsets, o, atol=1e-6), axis=1))
        if hit.size != 1:
            raise fail(
                "offset",
                o.tolist(),
                f"a lattice move with steps {self.step} and half-widths {self.half_width}",
            )
        return int(hit[0])


@dataclass(frozen=True)
class OperatingLimits:
    """Where the carrier may be: depth band and horizontal area.

    Attributes
    ----------
    min_depth : float
        Shallowest allowed depth (m), the surface margin.
    max_depth : float
        Deepest allowed depth (m): the smaller of the maximum operating depth and the sea floor
        less the bottom margin.
    x_range, y_range : (float, float)
        The operating area (m).
    """

    min_depth: float
    max_depth: float
    x_range: tuple[float, float]
    y_range: tuple[float, float]

    @property
    def box(self) -> tuple[np.ndarray, np.ndarray]:
        """The limits as boxes: ``lo = (x_min, y_min, min_depth)``, ``hi`` likewise (m)."""
        lo = np.array([self.x_range[0], self.y_range[0], self.min_depth], dtype=float)
        hi = np.array([self.x_range[1], self.y_range[1], self.max_depth], dtype=float)
        return lo, hi

    def feasible(self, positions: np.ndarray) -> np.ndarray:
        """:func:`inside_limits` of positions (..., 3): bool, shape (...)."""
        p = np.asarray(positions, dtype=float)
        flat = np.ascontiguousarray(p.reshape(-1, 3))
        return _inside_all(flat, *self.box).reshape(p.shape[:-1])
