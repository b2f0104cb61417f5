"""Registration of the scenarios with Gymnasium, and the one env-id check.

``bot_env/Scenario1-v0`` ... ``bot_env/Scenario4-v0`` (the paper's four, :data:`SCENARIO_IDS`)
and ``bot_env/Scenario5-v0`` (scenario 4 where hiding matters, :data:`EXTRA_SCENARIO_IDS`),
each backed by ``configs/scenarios/scenarioN.yaml``; ``"all"`` means the paper's four. No
``TimeLimit``: the env terminates after its scenario's ``horizon_steps``, whatever an override
sets them to. Importing :mod:`bot_env` registers them without importing PyRAM or the env.
"""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium as gym

from bot_env.validation import fail

#: the paper's four scenarios: what ``"all"`` means (the comparison, RL training, the tests)
SCENARIO_IDS = {f"bot_env/Scenario{i}-v0": f"scenario{i}" for i in range(1, 5)}
#: registered scenarios outside the paper, accepted wherever an id is given by name
EXTRA_SCENARIO_IDS = {"bot_env/Scenario5-v0": "scenario5"}
#: every registered id and its scenario file
ALL_SCENARIO_IDS = {**SCENARIO_IDS, **EXTRA_SCENARIO_IDS}
ENTRY_POINT = "bot_env.envs.bot_env:BOTEnv"


def register_envs() -> None:
    """Register every scenario id of :data:`ALL_SCENARIO_IDS` (idempotent)."""
    for env_id, scenario in ALL_SCENARIO_IDS.items():
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point=ENTRY_POINT,
            vector_entry_point="bot_env.envs.vector_env:BOTVectorEnv",
            kwargs={"scenario": scenario},
        )


def check_env_id(env_id: object, field: str = "env") -> str:
    """``env_id`` if it is one of :data:`ALL_SCENARIO_IDS`, else a ConfigError naming ``field``."""
    if not isinstance(env_id, str) or env_id not in ALL_SCENARIO_IDS:
        raise fail(field, env_id, f"one of {sorted(ALL_SCENARIO_IDS)}")
    return env_id


def check_env_ids(env_ids: str | Sequence[str], field: str = "env") -> list[str]:
    """A list of registered ids: ``"all"`` (alone or in the list) means the paper's four.

    Each id is checked with :func:`check_env_id`; an id given twice is an error (a repeated
    env would double its episodes).
    """
    if not isinstance(env_ids, (str, list, tuple)):
        raise fail(field, env_ids, f"'all' or a list from {sorted(ALL_SCENARIO_IDS)}")
    ids = [env_ids] if isinstance(env_ids, str) else list(env_ids)
    if not ids:
        raise fail(field, ids, f"'all' or a list from {sorted(ALL_SCENARIO_IDS)}")
    if "all" in ids:
        if len(ids) > 1:
            raise fail(field, ids, "'all' alone, or a list of ids without 'all'")
        return sorted(SCENARIO_IDS)
    for e in ids:
        check_env_id(e, field)
    repeated = sorted({e for e in ids if ids.count(e) > 1})
    if repeated:
        raise fail(field, ids, f"each id once (repeated: {repeated})")
    return ids
