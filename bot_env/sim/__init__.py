"""The simulation core: the state of N episodes as arrays and the functions that advance them.

:class:`~bot_env.sim.core.Simulator` holds N episodes of one scenario (carrier, targets, time,
detections, the TMA's filters) and steps them: carrier and target motion, the sonar equation
both ways, bearings and Doppler, TL lookup, stage cost, masks, belief and observation. Both
envs are thin layers over it (``bot_env.envs``), and the planner's branches start it from the
carrier's present knowledge (:meth:`~bot_env.sim.core.Simulator.start_branches`). See
``docs/architecture.md``.
"""

from bot_env.sim.branches import BranchState, prefix_positions
from bot_env.sim.core import Simulator
from bot_env.sim.outcome import Outcome
from bot_env.sim.state import EpisodeArrays

__all__ = ["BranchState", "EpisodeArrays", "Outcome", "Simulator", "prefix_positions"]
