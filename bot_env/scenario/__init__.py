"""Scenario files: everything that defines an episode, loaded from YAML and validated.

The registered scenarios (the paper's four and scenario 5) live in
``configs/scenarios/scenarioN.yaml``; a user's file
with the same keys works the same way (``BOTEnv(scenario="path/to/mine.yaml")``). A file may
inherit from another with ``base: NAME_OR_PATH`` and list only what differs (scenario 4 is
scenario 3 with another cost). Overrides given to ``gym.make(id, **overrides)`` are deep-merged
into the file before validation, so a typo in an override is reported like a typo in the file.

The parts: :mod:`~bot_env.scenario.config` (the validated :class:`Scenario`),
:mod:`~bot_env.scenario.loading` (files, ``base``, overrides, :func:`load_scenario`),
:mod:`~bot_env.scenario.sections` (each section's parser), :mod:`~bot_env.scenario.checks` (the
rules across sections), :mod:`~bot_env.scenario.bounds` (the physical bounds) and
:mod:`~bot_env.scenario.summary`; PyRAM's run-time estimate
(:mod:`bot_env.acoustics.run_estimate`) is exported here too.
"""

from bot_env.acoustics.run_estimate import (
    MAX_FIELD_MEMORY_BYTES,
    MAX_FIELD_SECONDS,
    PYRAM_SECONDS_PER_UNIT,
    SLOW_FIELD_SECONDS,
    FieldCost,
    SlowFieldWarning,
    field_cost,
)
from bot_env.scenario.bounds import (
    MAX_COORDINATE_M,
    MAX_FREQUENCY_HZ,
    MAX_POSITION_STD_M,
    MAX_REWARD_SCALE,
    MAX_TARGET_SPEED_MPS,
    MAX_VELOCITY_STD_MPS,
    MIN_FREQUENCY_HZ,
    TMA_BOUNDS,
)
from bot_env.scenario.config import CarrierConfig, CarrierSonarConfig, Scenario, TargetConfig
from bot_env.scenario.loading import (
    MAX_BASE_DEPTH,
    SCENARIO_OPTIONAL,
    SCENARIO_REQUIRED,
    STATE_SOURCES,
    deep_merge,
    load_scenario,
    parse_scenario,
    read_scenario_dict,
    resolve_base,
    shipped_scenarios,
)
from bot_env.scenario.summary import describe_scenario, tma_process_noise

__all__ = [
    "MAX_BASE_DEPTH",
    "MAX_COORDINATE_M",
    "MAX_FIELD_MEMORY_BYTES",
    "MAX_FIELD_SECONDS",
    "MAX_FREQUENCY_HZ",
    "MAX_POSITION_STD_M",
    "MAX_REWARD_SCALE",
    "MAX_TARGET_SPEED_MPS",
    "MAX_VELOCITY_STD_MPS",
    "MIN_FREQUENCY_HZ",
    "PYRAM_SECONDS_PER_UNIT",
    "SCENARIO_OPTIONAL",
    "SCENARIO_REQUIRED",
    "SLOW_FIELD_SECONDS",
    "STATE_SOURCES",
    "TMA_BOUNDS",
    "CarrierConfig",
    "CarrierSonarConfig",
    "FieldCost",
    "Scenario",
    "SlowFieldWarning",
    "TargetConfig",
    "deep_merge",
    "describe_scenario",
    "field_cost",
    "load_scenario",
    "parse_scenario",
    "read_scenario_dict",
    "resolve_base",
    "shipped_scenarios",
    "tma_process_noise",
]
