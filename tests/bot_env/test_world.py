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


@pytest.mark.parametrize("env_id", ["bot_env/Scenario3-v0", "bot_env/Scenario4-v0"])
def test_pair_costs_kernel_reuses_ranges_across_depths_exactly(env_id):
    """Positions in box order (depth fastest: runs of one horizontal point) take the kernel's
    cached-range path; it must give the reference costs and the same floats in any order."""
    world = gym.make(env_id).unwrapped.world
    rng = np.random.default_rng(2)
    k = world.scenario.n_targets
    xs, ys, zs = np.meshgrid([-300.0, 0.0, 450.0], [-100.0, 250.0], [0.0, 35.0, 200.0, 999.0])
    positions = np.stack([xs, ys, zs], axis=-1).transpose(1, 0, 2, 3).reshape(-1, 3)
    assert np.all(positions[1, :2] == positions[0, :2])  # runs of equal (x, y)
    targets = rng.uniform(-60e3, 60e3, (50, k, 2))  # includes ranges beyond the grid
    fast = world.pair_costs(positions, targets)
    reference = world.stage_cost(positions[:, None, :], targets[None, :, :, :])
    np.testing.assert_allclose(fast, reference, rtol=0, atol=1e-9)
    order = rng.permutation(len(positions))
    np.testing.assert_array_equal(world.pair_costs(positions[order], targets), fast[order])
    groups = rng.integers(0, 4, size=50)
    sums = world.pair_cost_group_sums(positions, targets, groups, 4)
    expected = np.stack([np.bincount(groups, weights=row, minlength=4) for row in fast])
    np.testing.assert_array_equal(sums, expected)
