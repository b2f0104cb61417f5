"""The world model's bulk cost kernel equals the reference numpy path."""

import gymnasium as gym
import numpy as np
import pytest

import bot_env  # noqa: F401


@pytest.mark.parametrize("env_id", ["bot_env/Scenario2-v0", "bot_env/Scenario4-v0"])
def test_pair_costs_kernel_equals_stage_cost(env_id):
    world = gym.make(env_id).unwrapped.world
    assert world._packed_fields() is not None  # the kernel path is the one under test
    rng = np.random.default_rng(1)
    k = world.scenario.n_targets
    positions = rng.uniform([-5e3, -5e3, -50.0], [5e3, 5e3, 1200.0], (40, 3))
    targets = rng.uniform(-60e3, 60e3, (70, k, 2))  # includes ranges beyond the grid
    fast = world.pair_costs(positions, targets)
    reference = world.stage_cost(positions[:, None, :], targets[None, :, :, :])
    assert fast.shape == (40, 70)
    np.testing.assert_allclose(fast, reference, rtol=0, atol=1e-9)
