"""TMA inside scenario 3's filtering-only prefix (0-22 min, two turns), over seeded episodes."""

import gymnasium as gym
import numpy as np
from scipy.stats import chi2

import bot_env  # noqa: F401  (registers the ids)

RUNS = 60


def position_error(record, t):
    m, w = record.tma_mean[t, 0], record.targets[t, 0]
    return float(np.hypot(m[0] - w[0], m[2] - w[2]))


def prefix_statistics():
    env = gym.make("bot_env/Scenario3-v0").unwrapped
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


def test_manoeuvres_shrink_the_error_and_the_filter_is_consistent():
    before, after, nees = prefix_statistics()
    # the two turns make range observable: the error falls several-fold
    assert np.median(after) < 0.4 * np.median(before), (np.median(before), np.median(after))
    # average NEES of the 5-D state inside its two-sided 95% chi-square interval
    lo, hi = chi2.ppf([0.025, 0.975], 5 * RUNS) / RUNS
    assert lo < nees.mean() < hi, (nees.mean(), lo, hi)
