"""The observation (bot_env/sim/observation.py) against BOTEnv's observation table written out.

Fast (no ocean, no env): ``scripts/mutate_kernels.py`` runs these with numba's JIT off for
each mutant of ``observation_rows`` and of the bounds (docs/validation.md, "Mutation testing").
"""

from __future__ import annotations

import math

import numpy as np

from bot_env.sim.observation import observation_rows, observation_space

#: BOTEnv's observation table: (low, high) of the carrier's 4 entries and a target's 9
CARRIER_TABLE = [(0.0, 11.0), (-1.0, 1.0), (-1.0, 1.0), (0.0, 1.0)]
TARGET_TABLE = [
    (-1000.0, 1000.0),
    (-1000.0, 1000.0),
    (-200.0, 200.0),
    (-200.0, 200.0),
    (0.0, 11.0),
    (0.0, 8.0),
    (0.0, 8.0),
    (-1.0, 1.0),
    (0.0, 1.0),
]


def test_space_is_the_documented_table():
    for k in (1, 2, 3):
        space = observation_space(k)
        table = CARRIER_TABLE + TARGET_TABLE * k
        assert space.shape == (4 + 9 * k,) and space.dtype == np.float32
        np.testing.assert_array_equal(space.low, np.array([lo for lo, _ in table], np.float32))
        np.testing.assert_array_equal(space.high, np.array([hi for _, hi in table], np.float32))
        assert space.low.dtype == np.float32 and space.high.dtype == np.float32


def test_space_with_planner_features_adds_one_entry_per_action_in_0_5():
    space = observation_space(2, "planner", 7)
    assert space.shape == (4 + 18 + 7,)
    np.testing.assert_array_equal(space.low[22:], np.zeros(7, np.float32))
    np.testing.assert_array_equal(space.high[22:], np.full(7, 5.0, np.float32))
    np.testing.assert_array_equal(space.low[:22], observation_space(2).low)
    assert observation_space(2, None, 7).shape == (22,)  # no features: n_actions unused
    assert observation_space(2, "planner").shape == (22,)  # n_actions 0 by default


def _reference(
    i, j, t, controlled, horizon, carrier, carrier_v, sin_h, cos_h, mean, cov, known, depth
):
    """One observation written out from the table (float64)."""
    out = [
        carrier[i, 2] / 1000.0,
        sin_h[t[i]],
        cos_h[t[i]],
        (horizon - controlled[i]) / horizon,
    ]
    for k in range(mean.shape[1]):
        if not known[j, k]:
            out += [0.0, 0.0, 0.0, 0.0, depth[k] / 1000.0, 0.0, 0.0, 0.0, 0.0]
            continue
        s, c = mean[j, k], cov[j, k]
        sx, sy = math.sqrt(max(c[0, 0], 1.0)), math.sqrt(max(c[2, 2], 1.0))
        rho = float(np.clip(c[0, 2] / (sx * sy), -1.0, 1.0))
        out += [
            (s[0] - carrier[i, 0]) / 1000.0,  # x (east) minus the carrier's, km
            (s[2] - carrier[i, 1]) / 1000.0,  # y (north)
            s[1] - carrier_v[j, 0],  # vx minus the carrier's, m/s
            s[3] - carrier_v[j, 1],
            depth[k] / 1000.0,
            math.log10(sx),
            math.log10(sy),
            rho,
            1.0,
        ]
    return np.array(out)


def test_rows_are_the_documented_entries():
    """Every entry of episodes ``rows`` (a permuted subset) from the table, with known and
    unknown targets, variances below 1 m^2 (std floored at 1 m) and correlations past +-1."""
    rng = np.random.default_rng(0)
    big_n, k, horizon, steps = 9, 3, 7, 12
    rows = np.array([4, 0, 7, 2, 8])
    n = rows.size
    t = rng.integers(0, steps + 1, big_n)
    controlled = rng.integers(0, horizon + 1, big_n)
    carrier = rng.normal(0.0, 3000.0, (big_n, 3))
    carrier[:, 2] = rng.uniform(20.0, 900.0, big_n)
    carrier_v = rng.normal(0.0, 3.0, (n, 2))
    heading = rng.uniform(-math.pi, math.pi, steps + 1)
    sin_h, cos_h = np.sin(heading), np.cos(heading)
    mean = rng.normal(0.0, 5000.0, (n, k, 4))
    mean[..., [1, 3]] = rng.normal(0.0, 4.0, (n, k, 2))
    a = rng.normal(0.0, 1.0, (n, k, 4, 4))
    cov = a @ np.swapaxes(a, -1, -2) * rng.choice([0.01, 1.0, 1e4, 1e6], (n, k, 1, 1))
    cov[0, 0, 0, 2] = cov[0, 0, 2, 0] = 5.0 * math.sqrt(cov[0, 0, 0, 0] * cov[0, 0, 2, 2])
    cov[1, 1, 0, 2] = cov[1, 1, 2, 0] = -5.0 * math.sqrt(cov[1, 1, 0, 0] * cov[1, 1, 2, 2])
    cov[2, 2, 0, 0] = 0.25  # below 1 m^2: the std is 1 m
    known = rng.random((n, k)) < 0.7
    known[0, 0] = known[1, 1] = known[2, 2] = True
    known[3, 0] = False
    depth = np.array([50.0, 300.0, 1200.0])
    got = observation_rows(
        rows, t, controlled, horizon, carrier, carrier_v, sin_h, cos_h, mean, cov, known, depth
    )
    assert got.shape == (n, 4 + 9 * k) and got.dtype == np.float64
    for j, i in enumerate(rows):
        want = _reference(
            i, j, t, controlled, horizon, carrier, carrier_v, sin_h, cos_h, mean, cov, known, depth
        )
        np.testing.assert_allclose(got[j], want, rtol=1e-12, atol=1e-12, err_msg=f"row {j}")
    assert got[0, 4 + 7] == 1.0 and got[1, 4 + 9 + 7] == -1.0  # correlations clipped
    assert got[2, 4 + 18 + 5] == 0.0  # log10(1 m)
