"""The simulation core: the state of N episodes as arrays and the functions that advance them.

:class:`~bot_env.sim.core.Simulator` steps them; both envs are thin layers over it
(``bot_env.envs``). See ``docs/architecture.md``.
"""

from bot_env.sim.branches import BranchState, prefix_positions
from bot_env.sim.core import Simulator
from bot_env.sim.state import EpisodeArrays, Outcome

__all__ = ["BranchState", "EpisodeArrays", "Outcome", "Simulator", "prefix_positions"]
