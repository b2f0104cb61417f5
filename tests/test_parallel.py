"""Parallel backends: same jobs, same results, whatever runs them."""

from __future__ import annotations

import dataclasses
import math
import operator

import pytest

from agents.evaluation import evaluate
from agents.parallel import check_backend, run_jobs
from bot_env.validation import ConfigError

TIMING_FIELDS = {"decision_p50_s", "decision_p95_s", "replan_p50_s", "replan_p95_s"}


def _comparable(results):
    """The results without wall times, NaN written as a string (NaN != NaN)."""
    return [
        {
            k: "nan" if isinstance(v, float) and math.isnan(v) else v
            for k, v in dataclasses.asdict(r).items()
            if k not in TIMING_FIELDS
        }
        for r in results
    ]


def test_run_jobs_keeps_job_order_on_local_processes():
    jobs = [(i, 10 - i) for i in range(7)]
    expected = [i * (10 - i) for i in range(7)]
    assert run_jobs(operator.mul, jobs) == expected
    assert run_jobs(operator.mul, jobs, workers=2) == expected


@pytest.mark.parametrize(
    ("backend", "workers", "field"),
    [("dask", 1, "backend"), ("local", 0, "workers"), ("local", 1.5, "workers")],
)
def test_bad_backend_or_workers_is_a_clear_error(backend, workers, field):
    with pytest.raises(ConfigError, match=field):
        check_backend(backend, workers)


def test_evaluation_results_do_not_depend_on_the_backend():
    """A small sweep (3 agents x 3 seeds of scenario 1, one episode per job) serially, on two
    local processes and on a local Ray: identical results apart from the wall times."""
    agents = ["random", "greedy", "mdp_paper"]
    kwargs = {"episodes": 3, "seed": 11, "progress": False, "chunk": 1}
    serial = evaluate("bot_env/Scenario1-v0", agents, **kwargs)
    assert len(serial) == 9 and [r.agent for r in serial[:3]] == ["random"] * 3
    assert len({r.mean_cost for r in serial}) > 3  # the sweep is not degenerate
    local = evaluate("bot_env/Scenario1-v0", agents, workers=2, **kwargs)
    assert _comparable(local) == _comparable(serial)
    pytest.importorskip("ray")
    on_ray = evaluate("bot_env/Scenario1-v0", agents, workers=2, backend="ray", **kwargs)
    assert _comparable(on_ray) == _comparable(serial)
