"""TMA in scenario 3: the filtering-only prefix (0-22 min, two turns), and close passes."""

import gymnasium as gym
import numpy as np
import pytest
from scipy.stats import chi2

import bot_env  # noqa: F401  (registers the ids)

RUNS = 60


def position_error(record, t):
    m, w = record.tma_mean[t, 0], record.targets[t, 0]
    return float(np.hypot(m[0] - w[0], m[2] - w[2]))


def prefix_statistics(**tma):
    env = gym.make("bot_env/Scenario3-v0", tma=tma).unwrapped
    f0 = env.scenario.targets[0].tonal_frequency
    before, after, nees = [], [], []
    for seed in range(RUNS):
        _, info = env.reset(seed=seed)
        h = env.privileged().episode_record()
        assert info["time_s"] == 22 * 60.0 and h.n_times == 23  # the prefix ran in reset

        before.append(position_error(h, 10))  # at the first turn
        after.append(position_error(h, 22))  # after both turns
        m, p, w = h.tma_mean[22, 0], h.tma_cov[22, 0], h.targets[22, 0]
        e = np.append(m[:4] - w, m[4] - f0)
        nees.append(float(e @ np.linalg.solve(p, e)))
        # before the first detection there is no estimate (NaN by convention); after it, no
        # NaN ever leaves the filter
        means = h.tma_mean[:, 0]
        started = np.isfinite(means).all(axis=1)
        assert started[-1] and np.all(started[np.argmax(started) :])
    return np.array(before), np.array(after), np.array(nees)


@pytest.mark.parametrize(
    ("tma", "ratio"),
    [
        # the prior velocity 0 +- 5 m/s: the error at the first turn is large
        ({"prior_velocity": "zero"}, 0.4),
        # the scenario's: the law's velocity (-4, -1) +- 1 m/s, a smaller error before the
        # turns (median 850 m on these seeds) that they still more than halve (370 m)
        ({}, 0.5),
    ],
)
def test_manoeuvres_shrink_the_error_and_the_filter_is_consistent(tma, ratio):
    before, after, nees = prefix_statistics(**tma)
    # the two turns make range observable: the error falls several-fold
    assert np.median(after) < ratio * np.median(before), (np.median(before), np.median(after))
    # average NEES of the 5-D state inside its two-sided 95% chi-square interval
    lo, hi = chi2.ppf([0.025, 0.975], 5 * RUNS) / RUNS
    assert lo < nees.mean() < hi, (nees.mean(), lo, hi)


def random_feasible_episode(seed, **tma):
    """Scenario 3 with uniform feasible moves from ``default_rng(10000 + seed)``: the record,
    the last info and the final position error (m)."""
    env = gym.make("bot_env/Scenario3-v0", tma=tma).unwrapped
    _, info = env.reset(seed=seed)
    rng = np.random.default_rng(10_000 + seed)
    done = False
    while not done:
        _, _, done, _, info = env.step(rng.choice(np.flatnonzero(info["action_mask"])))
    record = env.privileged().episode_record()
    return record, info, position_error(record, record.n_times - 1)


@pytest.mark.parametrize(
    ("seed", "tma", "fired_at"),
    [
        # the reproducer, with the prior the scenario had then (12 +- 6 km, 0 +- 5 m/s)
        (
            6114,
            {"prior_range_m": 12_000.0, "prior_range_std_m": 6_000.0, "prior_velocity": "zero"},
            37,
        ),
        # one of the 5 in 10^4 random-move episodes that still diverged with the auto range
        # prior (and the velocity prior 0 +- 5 m/s the scenario had then)
        (31016, {"prior_velocity": "zero"}, 42),
    ],
)
def test_close_pass_divergence_is_detected_and_recovered(seed, tma, fired_at):
    """The carrier passes within a few hundred metres of the target and the UKF, its sigma
    points spread over a kilometre around a target that the bearings sweep past, jumps tens
    of kilometres away while reporting ~1 km of standard deviation. Without the divergence
    test the error stays above 5 km to the end; with it the track is restarted at the close
    pass and ends within a few hundred metres, flagged in the info and the record."""
    _, _, lost = random_feasible_episode(seed, **{**tma, "nis_window": 0})
    assert lost > 5_000.0
    record, info, err = random_feasible_episode(seed, **tma)
    assert err < 500.0, err
    assert info["tma_reinitializations"].tolist() == [1]
    assert record.tma_reinitialized[:, 0].sum() == 1
    t = int(np.flatnonzero(record.tma_reinitialized[:, 0])[0])
    assert t == fired_at  # at the close pass
    assert record.controlled[t] and not record.tma_repaired[t]  # a restart, not a repair
    # consistent afterwards: the 4-D NEES of the last estimate is ordinary
    m, p, w = record.tma_mean[-1, 0], record.tma_cov[-1, 0], record.targets[-1, 0]
    e = m[:4] - w
    assert e @ np.linalg.solve(p[:4, :4], e) < chi2.ppf(0.999, 4)
