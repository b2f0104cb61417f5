"""The world model: one TL lookup and one cost serve the env's states and the planner's pairs."""

import gymnasium as gym
import numpy as np
import pytest

import bot_env  # noqa: F401


@pytest.mark.parametrize("env_id", ["bot_env/Scenario2-v0", "bot_env/Scenario4-v0"])
def test_pair_costs_kernel_equals_stage_cost(env_id):
    world = gym.make(env_id).unwrapped.world
    assert world.packed_fields() is not None  # the kernel path is the one under test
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


@pytest.mark.parametrize("env_id", ["bot_env/Scenario2-v0", "bot_env/Scenario4-v0"])
@pytest.mark.parametrize("n_states", [1, 7, 130, 256, 300])
def test_pair_cost_means_is_the_matrix_mean_to_the_last_bit(env_id, n_states):
    """The open-loop planner's costs (the mean over its sampled futures) without the (P, S)
    matrix: np.mean's floats, in box order (runs of one horizontal point) and shuffled."""
    world = gym.make(env_id).unwrapped.world
    assert world.packed_fields() is not None
    rng = np.random.default_rng(n_states)
    k = world.scenario.n_targets
    xs, ys, zs = np.meshgrid([-300.0, 0.0, 450.0], [-100.0, 250.0], [0.0, 35.0, 200.0, 999.0])
    positions = np.stack([xs, ys, zs], axis=-1).reshape(-1, 3)
    positions = np.concatenate([positions, rng.uniform(-5e3, 5e3, (20, 3))])
    targets = rng.uniform(-60e3, 60e3, (n_states, k, 2))  # includes ranges beyond the grid
    means = world.pair_cost_means(positions, targets)
    assert means.shape == (len(positions), 1)
    expected = world.pair_costs(positions, targets).mean(axis=1, keepdims=True)
    np.testing.assert_array_equal(means, expected)


@pytest.mark.parametrize("env_id", ["bot_env/Scenario2-v0", "bot_env/Scenario4-v0"])
def test_the_env_and_the_planner_cost_a_state_alike(env_id):
    """state_losses (the simulator's step) and pair_costs (the planner's window) give the same
    floats for the same (carrier, targets), and equal each field's own lookup and the cost
    written out: so the oracle's planned cost is the cost the env reports."""
    world = gym.make(env_id).unwrapped.world
    rng = np.random.default_rng(3)
    k = world.scenario.n_targets
    carrier = rng.uniform([-5e3, -5e3, 20.0], [5e3, 5e3, 900.0], (60, 3))
    targets = rng.uniform(-60e3, 60e3, (60, k, 2))
    cw, cs, cost = world.state_losses(carrier, targets)
    pairs = np.array([world.pair_costs(carrier[[i]], targets[[i]])[0, 0] for i in range(60)])
    np.testing.assert_array_equal(cost, pairs)
    r = np.hypot(targets[..., 0] - carrier[:, None, 0], targets[..., 1] - carrier[:, None, 1])
    for q in range(k):
        np.testing.assert_allclose(
            cw[:, q], world.cw_fields[q].tl(r[:, q], carrier[:, 2]), atol=1e-9
        )
        np.testing.assert_allclose(
            cs[:, q], world.cs_fields[q].tl(r[:, q], carrier[:, 2]), atol=1e-9
        )
    c = world.scenario.cost
    weights = np.asarray(c.weights)
    if c.kind == "detection":
        expected = (weights * cw).sum(axis=1)
    else:  # the paper's hide factor: 1 below low_db, epsilon above high_db, linear between
        h = c.hide
        f = np.interp(cs, [h.low_db, h.high_db], [1.0, h.epsilon])
        expected = (weights * cw * f).sum(axis=1)
    np.testing.assert_allclose(cost, expected, rtol=1e-12)


def test_a_non_finite_state_is_a_clear_error():
    from bot_env.acoustics.field import FieldLookupError

    world = gym.make("bot_env/Scenario1-v0").unwrapped.world
    with pytest.raises(FieldLookupError, match="finite"):
        world.state_losses(np.array([[0.0, np.nan, 100.0]]), np.zeros((1, 1, 2)))
