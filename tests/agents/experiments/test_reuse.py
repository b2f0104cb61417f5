"""``--reuse``: which episodes of an earlier run are taken, checked and recorded."""

from __future__ import annotations

import dataclasses
import json

import pytest

from agents.experiments.evaluation import EpisodeResult
from agents.experiments.outputs import EPISODES_FILE, RUN_FILE, open_run_folder
from agents.experiments.reuse import (
    TIMING_FIELDS,
    Reused,
    differing_fields,
    record_of,
    reusable_episodes,
    reuse_sentence,
    spot_check,
)
from bot_env.validation import ConfigError

SEEDS = range(1, 3)
PAIRS = {"e": [("greedy", "greedy"), ("ppo", "ppo:/m/0.zip")], "f": [("greedy", "greedy")]}


def _result(env: str, agent: str, seed: int, cost: float = 70.0) -> EpisodeResult:
    nan = float("nan")
    return EpisodeResult(env, agent, seed, 40, cost, 1.0, 0.0, nan, 1e-4, 2e-4, nan, nan, 0, nan)


def _source_run(path, version: str = "9.9", agents=None, envs=None) -> None:
    """A finished run folder: greedy on env e (seeds 1-3) and a PPO model (seed 1)."""
    settings = {
        "command": "bot compare",
        "version": version,
        "agents": agents or {"e": [("greedy", "greedy"), ("ppo", "ppo:/m/0.zip")]},
        "models": {"/m/0.zip": "aaa"},
    }
    if envs is not None:
        settings["envs"] = envs
    folder = open_run_folder(path)
    folder.start(settings)
    results = [_result("e", "greedy", s) for s in (1, 2, 3)] + [_result("e", "ppo", 1)]
    folder.record(results)


def _one_line(err: pytest.ExceptionInfo) -> str:
    message = str(err.value)
    assert "\n" not in message and message.startswith("reuse:")
    return message


def _reuse(tmp_path, pairs=PAIRS, digests=None, version="9.9", seeds=SEEDS):
    digests = {"/m/0.zip": "aaa"} if digests is None else digests
    return reusable_episodes(tmp_path / "a", tmp_path / "b", pairs, digests, version, seeds)


def test_reuse_takes_only_pairs_with_the_same_spec_and_model_file(tmp_path):
    _source_run(tmp_path / "a")
    reused = _reuse(tmp_path)
    assert reused.pairs == {"e": ["greedy", "ppo"]}  # env f: that run did not have it
    assert sorted(reused.episodes) == [("e", "greedy", 1), ("e", "greedy", 2), ("e", "ppo", 1)]
    assert reused.source == str((tmp_path / "a").resolve())
    retrained = _reuse(tmp_path, digests={"/m/0.zip": "bbb"})
    assert retrained.pairs == {"e": ["greedy"]}  # the same path, another model: run again
    relabelled = {"e": [("greedy", "random"), ("ppo", "ppo:/m/1.zip")]}
    assert _reuse(tmp_path, relabelled, {"/m/1.zip": "aaa"}).pairs == {}


def test_reuse_takes_only_this_runs_seeds(tmp_path):
    _source_run(tmp_path / "a")
    reused = _reuse(tmp_path, seeds=range(2, 10))
    assert sorted(reused.episodes) == [("e", "greedy", 2), ("e", "greedy", 3)]
    assert reused.pairs == {"e": ["greedy"]}  # ppo has no episode among these seeds


def test_reuse_reads_a_bot_eval_folder(tmp_path):
    pairs = [("greedy", "greedy")]
    _source_run(tmp_path / "a", agents=pairs, envs=["e", "f"])
    assert _reuse(tmp_path, {"f": pairs}).pairs == {}  # f: that run has no episodes of it
    assert _reuse(tmp_path, {"e": pairs, "f": pairs}).pairs == {"e": ["greedy"]}


def test_reuse_refuses_another_version_its_own_folder_and_no_run(tmp_path):
    _source_run(tmp_path / "a", version="0.0")
    with pytest.raises(ConfigError) as err:
        _reuse(tmp_path)
    message = _one_line(err)
    assert "9.9" in message and "'0.0'" in message
    with pytest.raises(ConfigError) as err:
        reusable_episodes(tmp_path / "a", tmp_path / "a", PAIRS, {}, "0.0", SEEDS)
    assert "--resume" in _one_line(err)
    (tmp_path / "c").mkdir()
    for content in (None, '{"settings": {"agents": 3}}', '{"settings": {"agents": {}}}'):
        if content is not None:
            (tmp_path / "c" / RUN_FILE).write_text(content)
        with pytest.raises(ConfigError) as err:
            reusable_episodes(tmp_path / "c", tmp_path / "b", PAIRS, {}, "9.9", SEEDS)
        assert RUN_FILE in _one_line(err) and EPISODES_FILE in str(err.value)


def test_reuse_reads_a_run_that_is_still_writing_without_touching_it(tmp_path):
    _source_run(tmp_path / "a")
    journal = tmp_path / "a" / EPISODES_FILE
    data = journal.read_bytes()
    journal.write_bytes(data + data[:40])  # that run is writing its fifth line
    assert len(_reuse(tmp_path).episodes) == 3
    assert journal.read_bytes() == data + data[:40]  # not cut: it is the other run's file


def test_spot_check_runs_each_pairs_first_episode_and_refuses_a_difference(tmp_path):
    _source_run(tmp_path / "a")
    reused = _reuse(tmp_path)
    calls = []

    def same(pairs, seed):
        calls.append((seed, {e: [label for label, _ in p] for e, p in pairs.items()}))
        return [
            dataclasses.replace(reused.episodes[(e, label, seed)], decision_p50_s=1.0)
            for e, p in pairs.items()
            for label, _ in p
        ]  # another measured time: still the same episode

    assert spot_check(reused, PAIRS, same) == [("e", "greedy", 1), ("e", "ppo", 1)]
    assert calls == [(1, {"e": ["greedy", "ppo"]})]

    def other(pairs, seed):
        return [dataclasses.replace(r, mean_cost=r.mean_cost + 1e-12) for r in same(pairs, seed)]

    with pytest.raises(ConfigError) as err:
        spot_check(reused, PAIRS, other)
    message = _one_line(err)
    assert "greedy on e (seed 1)" in message and "differing: mean_cost" in message


def test_differing_fields_ignore_times_and_equal_nans():
    a = _result("e", "greedy", 1)
    timed = dataclasses.replace(a, **{name: 9.0 for name in TIMING_FIELDS})
    assert differing_fields(a, timed) == []
    assert differing_fields(a, dataclasses.replace(a, tma_rmse_m=3.0, steps=41)) == [
        "steps",
        "tma_rmse_m",
    ]


def test_the_record_and_the_sentence_count_what_was_taken():
    reused = Reused("/runs/a", {("e", "greedy", 1): _result("e", "greedy", 1)}, {"e": ["greedy"]})
    record = record_of(reused, 1, [("e", "greedy", 1)])
    assert json.loads(json.dumps(record)) == {
        "from": "/runs/a",
        "pairs": {"e": ["greedy"]},
        "episodes": 1,
        "checked": [["e", "greedy", 1]],
    }
    empty = record_of(reused, 0, [])  # a resumed run that had them all already
    text = reuse_sentence([record, empty], 5)
    assert "1 episodes of 1 of the 5 (scenario, agent) pairs" in text and "`/runs/a`" in text
    assert "e: greedy" in text and "1 of them" in text
    assert reuse_sentence([empty], 5) == ""
