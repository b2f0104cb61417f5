"""Registration of the paper's four scenarios with Gymnasium.

``bot_env/Scenario1-v0`` ... ``bot_env/Scenario4-v0``, each backed by
``configs/scenarios/scenarioN.yaml``; ``max_episode_steps`` is the file's ``horizon_steps``.
Importing :mod:`bot_env` registers them; nothing heavy (PyRAM, the env module) is imported.
"""

from __future__ import annotations

import gymnasium as gym

SCENARIO_IDS = {f"bot_env/Scenario{i}-v0": f"scenario{i}" for i in range(1, 5)}
ENTRY_POINT = "bot_env.envs.bot_env:BOTEnv"


def register_envs() -> None:
    """Register the four scenario ids (idempotent)."""
    from bot_env.scenario import read_scenario_dict

    for env_id, scenario in SCENARIO_IDS.items():
        if env_id in gym.registry:
            continue
        horizon = read_scenario_dict(scenario)["horizon_steps"]
        gym.register(
            id=env_id,
            entry_point=ENTRY_POINT,
            kwargs={"scenario": scenario},
            max_episode_steps=int(horizon),
        )
