"""PRIVILEGED: the planner given the true present target state (the regret decomposition).

The clairvoyant oracle knows the whole future; a causal agent knows neither the future nor,
with TMA, the present. This reference sits between them: at every decision it is the default
planner (:class:`~agents.planning.planner.QuantizedMDPPlanner`, open-loop feedback) whose
belief is replaced by the true present target state with zero covariance, so that it plans
against futures sampled from the target's motion model starting at the truth — exactly what
the planner does in scenarios 1-2, where the state is known. So, for the planner,

    regret = (planner - reference) + (reference - oracle)

splits into the *price of the estimate* (what the TMA error costs) and the *price of the
unknown future* (what no knowledge of the present removes). In scenarios 1-2 the belief is the
truth already and the reference decides as the planner does (same seed, same decisions).
Not a causal policy: like the oracle, it must be given the env and reads
``env.privileged().target_trajectories()``.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from typing_extensions import override

from agents.base import Info, unwrap
from agents.planning.planner import PlannerConfig, QuantizedMDPPlanner
from bot_env.envs.decision_view import DecisionView


class KnownPresentStatePlanner(QuantizedMDPPlanner):
    """PRIVILEGED: the planner deciding from the true present target state (module docstring).

    Parameters
    ----------
    env : gym.Env
        The env it acts in (wrappers allowed); not a mission, since it reads the truth.
    seed : int
        Seed of the planner's sampled futures (same seed, same decisions).
    config : PlannerConfig or dict, optional
        The planner's settings (default: the default planner's).
    """

    name = "mdp_present"
    privileged = True

    def __init__(
        self, env: gym.Env, seed: int = 0, config: PlannerConfig | dict | None = None
    ) -> None:
        if not isinstance(env, gym.Env):
            raise TypeError(
                f"env: got {type(env).__name__}; allowed: a bot_env env (wrappers allowed): the "
                "known-present-state reference reads the true state, which a mission does not hold"
            )
        super().__init__(env, seed, config)
        self.name = "mdp_present"
        self._env = unwrap(env)

    def truth_view(self, info: Info) -> DecisionView:
        """``info`` with its belief replaced by the true state at ``info["time_index"]``.

        Returns
        -------
        DecisionView
            ``belief_mean`` (K, 4) the true states (x, vx, y, vy) (m, m/s), ``belief_cov``
            (K, 4, 4) zeros, ``belief_known`` (K,) all True; every other key as
            in ``info``.
        """
        t = int(info["time_index"])
        truth = self._env.privileged().target_trajectories()[t]  # (K, 4)
        values = dict(info)
        values["belief_mean"] = truth
        values["belief_cov"] = np.zeros((*truth.shape, truth.shape[-1]))
        values["belief_known"] = np.ones(truth.shape[0], dtype=bool)
        return DecisionView(values)

    @override
    def reset(self, observation: np.ndarray, info: Info) -> None:
        super().reset(observation, self.truth_view(info))

    @override
    def act(self, observation: np.ndarray, info: Info) -> int:
        return super().act(observation, self.truth_view(info))


__all__ = ["KnownPresentStatePlanner"]
