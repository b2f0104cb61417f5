"""The convergence criterion of the RL baselines: the trend over the last 30% of a curve."""

import numpy as np
import pytest
from scipy import stats

from agents.experiments.convergence import tail_trend
from bot_env.validation import ConfigError

STEPS = np.arange(1, 31) * 100_000.0  # 30 evaluations, 1e5 .. 3e6


def test_a_still_falling_curve_is_not_flat_and_its_improvement_is_the_line_s():
    cost = 75.0 - 1e-6 * STEPS  # 1 dB per 1e6 steps: 0.9 dB over the last 9e5 steps
    trend = tail_trend(STEPS, cost)
    assert trend.start_step == 2_100_000 and trend.end_step == 3_000_000
    assert trend.n_points == 10  # 2.1e6 .. 3e6
    assert trend.improvement_db == pytest.approx(0.9)
    assert trend.first_db == pytest.approx(72.9) and trend.last_db == pytest.approx(72.0)
    assert not trend.flat


def test_a_plateau_with_noise_is_flat_and_the_interval_is_the_regression_s():
    rng = np.random.default_rng(0)
    cost = 70.0 + 0.2 * rng.standard_normal(STEPS.size)
    trend = tail_trend(STEPS, cost)
    sel = STEPS >= 2_100_000
    fit = stats.linregress(STEPS[sel], cost[sel])
    span = 900_000.0
    assert trend.improvement_db == pytest.approx(-fit.slope * span)
    half = stats.t.ppf(0.975, sel.sum() - 2) * fit.stderr * span
    assert trend.ci_high_db - trend.ci_low_db == pytest.approx(2 * half)
    assert trend.flat == (trend.improvement_db < 0.1)
    # the early, steep part of the curve does not enter
    steep = cost.copy()
    steep[~sel] += 50.0
    assert tail_trend(STEPS, steep).improvement_db == pytest.approx(trend.improvement_db)


def test_the_threshold_and_tail_are_honoured():
    cost = 75.0 - 1e-7 * STEPS  # 0.09 dB over the last 30%
    assert tail_trend(STEPS, cost).flat
    assert not tail_trend(STEPS, cost, threshold=0.05).flat
    assert tail_trend(STEPS, cost, tail=0.5).improvement_db == pytest.approx(0.15)


def test_a_continued_run_is_judged_on_its_own_points():
    steps = np.arange(1, 41) * 100_000.0  # 3e6 from a first run, then 1e6 continued
    cost = 72.0 - 1e-6 * np.minimum(steps, 3e6)  # flat from 3e6 on
    cost[:30] += 0.8  # the first run's points saw other episodes: an offset
    mixed = tail_trend(steps, cost)  # the last 30% (2.8e6..) straddles the two: a false drop
    assert mixed.n_points == 13 and not mixed.flat
    own = tail_trend(steps, cost, after=3e6)
    assert own.start_step == 2_800_000 and own.n_points == 10  # the span is still 30%
    assert own.improvement_db == pytest.approx(0.0, abs=1e-9) and own.flat
    falling = cost - 1e-7 * np.maximum(steps - 3e6, 0)  # 0.1 dB per 1e6 in the continuation
    # the slope of the continuation over the criterion's whole span (1.2e6), not its own 1e6
    assert tail_trend(steps, falling, after=3e6).improvement_db == pytest.approx(0.12)
    # a continuation earlier than the tail's start changes nothing
    early = tail_trend(steps, cost, after=1e6)
    assert early.n_points == mixed.n_points and early.improvement_db == mixed.improvement_db


@pytest.mark.parametrize(
    ("steps", "cost", "match"),
    [
        (STEPS, np.ones(5), "shape"),
        (STEPS[::-1], np.ones(30), "increasing"),
        (STEPS, np.r_[np.ones(29), np.nan], "finite"),
        (np.array([1e5, 3e6]), np.ones(2) * 70, None),  # 1 point in the tail
    ],
)
def test_bad_curves_are_refused_with_the_field(steps, cost, match):
    with pytest.raises(ConfigError, match=match or "at least 2 evaluations"):
        tail_trend(steps, cost)
    with pytest.raises(ConfigError, match="tail"):
        tail_trend(STEPS, np.ones(30), tail=0.0)
