"""The clairvoyant oracle's planned cost is the cost the env then charges it (issue 24, point 7).

The oracle (:class:`agents.baselines.ClairvoyantOracle`) plans once per episode, at its first
decision, by the exact DP against the episode's true future target path
(``env.privileged().target_trajectories()``), and follows the plan. The carrier's motion is
deterministic and the stage cost depends only on the carrier's and the targets' true positions
(not on the TMA estimate, nor on the detector's random draws), so the plan's value
(``planned_cost``: the DP's total over the controlled steps / their number) must be the mean
stage cost the env records over the episode's controlled steps — the oracle row of the
published tables — in every scenario, including 3-5 where the agents see the target only
through TMA (the oracle does not) and scenario 5 whose cost adds the counter-detection term.
The two agree to rounding only (1e-13 dB measured): the DP adds the stage costs backwards from
the mission's end, the episode result is ``np.mean`` of the recorded costs.

Fails, for instance, if the oracle reads the target's path one step off
(``target_trajectories()[t + 1 : ...]``): its plan is then valued against the wrong path.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from agents.baselines import ClairvoyantOracle
from agents.experiments.evaluation import play_episode

SEEDS = (0, 1, 2)


@pytest.mark.parametrize("scenario", [1, 2, 3, 4, 5])
def test_oracle_plan_cost_is_the_episodes_realised_mean_cost(scenario):
    env = gym.make(f"bot_env/Scenario{scenario}-v0")
    oracle = ClairvoyantOracle(env)
    for seed in SEEDS:
        result, record = play_episode(env, oracle, seed)
        controlled = record.controlled
        realised = float(np.mean(record.cost[controlled]))
        assert result.mean_cost == realised
        assert result.steps == np.count_nonzero(controlled) > 0
        assert result.replaced_fraction == 0.0  # every planned move was feasible and applied
        assert np.isfinite(oracle.planned_cost)
        np.testing.assert_allclose(oracle.planned_cost, realised, rtol=1e-12, atol=0)
    env.close()
