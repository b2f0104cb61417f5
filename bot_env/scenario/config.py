"""What a validated scenario holds: :class:`Scenario` and its carrier, target and sonar parts.

Built by :func:`bot_env.scenario.parse_scenario` (from a mapping) and
:func:`bot_env.scenario.load_scenario` (from a file); immutable.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bot_env.acoustics.settings import FieldGrid, SolverSettings
from bot_env.acoustics.sonar import PassiveSonar
from bot_env.costs import CostConfig
from bot_env.models.carrier import ActionLattice, NominalCourse, OperatingLimits
from bot_env.models.targets import NCVTargetModel
from bot_env.ocean import Ocean


@dataclass(frozen=True)
class CarrierConfig:
    """The carrier's start, course, control lattice, limits and radiated tonal."""

    position: np.ndarray  # (3,) m
    course: NominalCourse
    lattice: ActionLattice
    surface_margin: float  # m
    bottom_margin: float  # m
    max_operating_depth: float  # m
    source_level: float  # dB re 1 uPa^2 @ 1 m
    radiated_frequency: float  # Hz


def operating_limits(
    carrier: CarrierConfig, ocean: Ocean, x_range: tuple[float, float], y_range: tuple[float, float]
) -> OperatingLimits:
    """The carrier's depth and area limits: the margins, the shallowest floor, the area (m)."""
    return OperatingLimits(
        min_depth=carrier.surface_margin,
        max_depth=min(carrier.max_operating_depth, ocean.min_depth - carrier.bottom_margin),
        x_range=x_range,
        y_range=y_range,
    )


@dataclass(frozen=True)
class TargetConfig:
    """One target: depth, initial law N(mean, cov) of (x, vx, y, vy), motion noise, tonal."""

    name: str
    depth: float  # m
    initial_mean: np.ndarray  # (4,)
    initial_cov: np.ndarray  # (4, 4)
    model: NCVTargetModel
    tonal_frequency: float  # Hz
    source_level: float  # dB re 1 uPa^2 @ 1 m


@dataclass(frozen=True)
class CarrierSonarConfig:
    """The carrier's passive sonar: the sonar equation terms plus measurement noise."""

    equation: PassiveSonar
    bearing_std_deg: float
    frequency_std_hz: float
    require_detection: bool


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (see ``configs/scenarios/scenario1.yaml`` for every key)."""

    name: str
    description: str
    ocean: Ocean
    time_step: float
    horizon_steps: int
    prefix_steps: int
    x_range: tuple[float, float]
    y_range: tuple[float, float]
    carrier: CarrierConfig
    targets: tuple[TargetConfig, ...]
    sonar: CarrierSonarConfig
    target_sonar: PassiveSonar
    cost: CostConfig
    reward_scale: float
    state_source: str
    tma: Any  # bot_env.tma.TMAConfig or None
    grid: FieldGrid
    solver: SolverSettings
    #: the merged mapping this scenario was parsed from (``base`` and overrides resolved), so
    #: that a stored :class:`~bot_env.record.EpisodeRecord` can rebuild its scenario
    spec: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def n_targets(self) -> int:
        """Number of targets K."""
        return len(self.targets)

    @property
    def total_steps(self) -> int:
        """Prefix (filtering-only) steps plus controlled steps."""
        return self.prefix_steps + self.horizon_steps
