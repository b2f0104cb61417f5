"""Episode records: what the env writes, cut, saved and loaded without pickles."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import bot_env  # noqa: F401
from bot_env.record import ARRAY_FIELDS, EpisodeRecord
from bot_env.validation import ConfigError


@pytest.fixture(scope="module")
def record():
    env = gym.make("bot_env/Scenario3-v0", horizon_steps=4)
    _, info = env.reset(seed=2)
    for a in (22, 0, 44, 22):
        env.step(a)
    return env.unwrapped.privileged().episode_record()


def test_rows_per_time_with_the_prefix(record):
    assert record.n_times == 22 + 4 + 1 and record.n_targets == 1
    assert record.controlled.sum() == 4 and not record.controlled[:23].any()
    assert record.tma_mean.shape == (27, 1, 5) and record.tma_cov.shape == (27, 1, 5, 5)
    assert list(record.requested_action[-4:]) == [22, 0, 44, 22]
    assert (record.requested_action[:23] == -1).all()
    assert record.controlled_costs().shape == (4,)


def test_head_is_the_episode_as_it_stood(record):
    head = record.head(10)
    assert head.n_times == 10
    np.testing.assert_array_equal(head.carrier, record.carrier[:10])
    with pytest.raises(ConfigError, match="n: got 0"):
        record.head(0)


def test_save_and_load_round_trip(record, tmp_path):
    path = record.save(tmp_path / "ep.npz")
    back = EpisodeRecord.load(path)
    for name in ARRAY_FIELDS:
        np.testing.assert_array_equal(getattr(back, name), getattr(record, name), err_msg=name)
    assert back.scenario.name == "scenario3" and back.seed == 2
    assert back.scenario.horizon_steps == 4  # the override travels with the record
    with np.load(path, allow_pickle=False) as data:  # no pickles inside
        assert "meta" in data.files
    with pytest.raises(ConfigError, match=r"ending in \.npz"):
        record.save(tmp_path / "ep.pkl")
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(ConfigError, match="not an episode record"):
        EpisodeRecord.load(tmp_path / "bad.npz")


def test_reinitialization_flags_and_files_without_them(record, tmp_path):
    """``tma_reinitialized`` (T, K): the filter's divergence restarts; a file written before
    the field existed loads with all False."""
    assert record.tma_reinitialized.shape == (record.n_times, 1)
    assert record.tma_reinitialized.dtype == bool and not record.tma_reinitialized.any()
    assert record.head(5).tma_reinitialized.shape == (5, 1)
    path = record.save(tmp_path / "ep.npz")
    with np.load(path, allow_pickle=False) as data:
        old = {name: data[name] for name in data.files if name != "tma_reinitialized"}
    np.savez_compressed(tmp_path / "old.npz", **old)
    back = EpisodeRecord.load(tmp_path / "old.npz")
    np.testing.assert_array_equal(back.tma_reinitialized, np.zeros((record.n_times, 1), bool))
    np.testing.assert_array_equal(back.tma_mean, record.tma_mean)
