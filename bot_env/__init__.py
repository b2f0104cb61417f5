"""bot_env: bearings-only tracking with trajectory control, as a Gymnasium environment.

The world model: ocean and acoustics (PyRAM transmission-loss fields), carrier and targets,
passive sonar, onboard TMA, costs. Nothing in this package knows any agent. Importing it
registers five scenarios: ``bot_env/Scenario1-v0`` ... ``bot_env/Scenario4-v0`` (the
paper's four) and ``bot_env/Scenario5-v0`` (where the target's sonar can hear the carrier).
"""

from bot_env.registration import SCENARIO_IDS, register_envs

__version__ = "0.1.0"

register_envs()

__all__ = ["SCENARIO_IDS", "__version__", "register_envs"]
