"""bot_env: bearings-only tracking with trajectory control, as a Gymnasium environment.

The world model: ocean and acoustics (PyRAM transmission-loss fields), carrier and targets,
passive sonar, onboard TMA, costs. Nothing in this package knows any agent.
"""

__version__ = "0.1.0"
