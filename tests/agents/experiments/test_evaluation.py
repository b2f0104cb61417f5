"""``run_evaluation``: each finished episode reported, known episodes not run again."""

from __future__ import annotations

import dataclasses

import pytest

from agents.experiments import evaluation
from agents.experiments.evaluation import run_evaluation

ENV = "bot_env/Scenario1-v0"
PAIRS = {ENV: [("greedy", "greedy"), ("oracle", "oracle")]}


@pytest.fixture
def played(monkeypatch):
    """The (agent, seed) of every episode this process plays."""
    calls: list[tuple[str, int]] = []
    real = evaluation.play_episode

    def counting(env, agent, seed, env_id="", **kwargs):
        calls.append((agent.name, int(seed)))
        return real(env, agent, seed, env_id, **kwargs)

    monkeypatch.setattr(evaluation, "play_episode", counting)
    return calls


def test_each_episode_is_reported_as_it_finishes(played):
    heard: list[list] = []
    ev = run_evaluation(PAIRS, 3, 10, progress=False, on_results=heard.append)
    assert [len(h) for h in heard] == [1] * 6  # one call per episode, not per batch of seeds
    assert [(r.agent, r.seed) for h in heard for r in h] == played
    assert [(r.agent, r.seed) for r in ev.results] == [
        (a, s) for a in ("greedy", "oracle") for s in (10, 11, 12)
    ]


def test_known_episodes_are_not_run_again_and_keep_their_results(played):
    fresh = run_evaluation(PAIRS, 3, 10, progress=False)
    played.clear()
    by_key = {(r.env_id, r.agent, r.seed): r for r in fresh.results}
    # a marked result shows that the known one is returned, not a re-run of its episode
    known = {k: by_key[k] for k in [(ENV, "greedy", 10), (ENV, "greedy", 11), (ENV, "oracle", 12)]}
    known[(ENV, "greedy", 11)] = dataclasses.replace(by_key[(ENV, "greedy", 11)], steps=-1)
    heard: list = []
    ev = run_evaluation(
        PAIRS,
        3,
        10,
        progress=False,
        done=known,
        keep_records=[(ENV, "greedy", 10)],  # known, but its record is wanted: run again
        on_results=heard.extend,
    )
    assert sorted(played) == [("greedy", 10), ("greedy", 12), ("oracle", 10), ("oracle", 11)]
    assert sorted((r.agent, r.seed) for r in heard) == [
        ("greedy", 12),
        ("oracle", 10),
        ("oracle", 11),
    ]  # the re-run figure episode is not reported twice
    assert (ENV, "greedy", 10) in ev.records
    assert ev.results[1].steps == -1  # the known result, in its place
    assert ev.results[0] is known[(ENV, "greedy", 10)]
    known[(ENV, "greedy", 11)] = by_key[(ENV, "greedy", 11)]
    again = run_evaluation(PAIRS, 3, 10, progress=False, done=known)
    assert _comparable(again.results) == _comparable(fresh.results)


def _comparable(results):
    """Without the measured times; NaN as a string (NaN != NaN)."""
    return [
        {
            k: "nan" if v != v else v
            for k, v in dataclasses.asdict(r).items()
            if not k.endswith("_s")  # decision and replanning times
        }
        for r in results
    ]
