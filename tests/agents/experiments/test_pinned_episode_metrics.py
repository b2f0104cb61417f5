"""An episode result's TMA error and detection shares pinned to its record, by hand.

``tma_rmse_m``, ``detection_fraction`` and ``counter_detection_fraction`` of
:func:`agents.experiments.evaluation.play_episode` recomputed with plain numpy from the episode
record's arrays, with the definitions of docs/results.md and ``tma_rmse``'s docstring: over the
controlled steps only (not the filtering prefix), the detection shares the mean over steps and
targets, the RMSE the root of the mean over steps (with a track) of the mean over tracked
targets of the squared horizontal position error.

The episode: scenario 5 (its TL fields: scenario 3's and 4's) with a short prefix and horizon
and the carrier's detection threshold raised by 5 dB, so that the target is heard in some steps
only, the track starts after control has begun (two controlled steps without a track) and the
target hears the carrier in some steps; a seeded random agent. Seed 1's track starts two
controlled steps late; seed 0's exists from the first filtering step, so an RMSE over the prefix
too would differ.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from agents.experiments.evaluation import play_episode
from agents.registry import make_agent

SEEDS = (0, 1)


@pytest.fixture(scope="module")
def episodes():
    env = gym.make(
        "bot_env/Scenario5-v0",
        horizon_steps=10,
        prefix_steps=5,
        sonar={"detection_threshold": 15.0},
    )
    out = {seed: play_episode(env, make_agent("random", env, seed=seed), seed) for seed in SEEDS}
    env.close()
    return out


def test_the_episodes_exercise_every_case(episodes):
    for _, rec in episodes.values():
        controlled = np.flatnonzero(rec.controlled)
        assert controlled.size == 10 and rec.controlled.size == 16  # reset, 5 prefix, 10 steps
        assert 0 < rec.detected[controlled].sum() < controlled.size
        assert rec.detected[~rec.controlled].mean() != rec.detected[controlled].mean()
        assert 0 < rec.counter_detected[controlled].sum() < controlled.size
    no_track = {seed: np.isnan(rec.tma_mean[:, 0, 0]) for seed, (_, rec) in episodes.items()}
    late = episodes[1][1].controlled
    assert no_track[1][late].any() and not no_track[1][late].all()  # starts under control
    assert not no_track[0].any()  # a track in every filtering step too


@pytest.mark.parametrize("seed", SEEDS)
def test_detection_shares_are_over_the_controlled_steps_and_targets(episodes, seed):
    result, rec = episodes[seed]
    steps, n_targets = 0, rec.detected.shape[1]
    heard = counter = 0
    for t in range(rec.controlled.size):
        if rec.controlled[t]:
            steps += 1
            heard += int(np.sum(rec.detected[t]))
            counter += int(np.sum(rec.counter_detected[t]))
    assert result.steps == steps
    assert result.detection_fraction == pytest.approx(heard / (steps * n_targets), abs=1e-15)
    assert result.counter_detection_fraction == pytest.approx(
        counter / (steps * n_targets), abs=1e-15
    )


@pytest.mark.parametrize("seed", SEEDS)
def test_tma_rmse_is_over_the_controlled_steps_of_tracks_that_exist(episodes, seed):
    result, rec = episodes[seed]
    per_step = []
    for t in np.flatnonzero(rec.controlled):
        dx = rec.tma_mean[t, :, 0] - rec.targets[t, :, 0]  # x (m)
        dy = rec.tma_mean[t, :, 2] - rec.targets[t, :, 2]  # y (m)
        tracked = ~np.isnan(rec.tma_mean[t, :, 0])
        if tracked.any():
            per_step.append(np.mean(dx[tracked] ** 2 + dy[tracked] ** 2))
    assert len(per_step) == int(rec.controlled.sum()) - (2 if seed == 1 else 0)
    expected = float(np.sqrt(np.mean(per_step)))
    assert np.isfinite(result.tma_rmse_m)
    assert result.tma_rmse_m == pytest.approx(expected, rel=1e-12)
