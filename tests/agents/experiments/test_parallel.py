"""Parallel backends: same jobs, same results, whatever runs them."""

from __future__ import annotations

import dataclasses
import math
import operator
import time

import pytest

from agents.experiments.evaluation import evaluate
from agents.experiments.parallel import check_backend, run_jobs
from agents.experiments.reuse import TIMING_FIELDS  # the measured wall times
from bot_env.validation import ConfigError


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


def _slow_square(x: int, delay_s: float) -> int:
    time.sleep(delay_s)
    return x * x


def test_run_jobs_keeps_job_order_when_jobs_finish_out_of_order():
    """Earlier jobs sleep longer, so they finish last on two processes."""
    jobs = [(i, 0.3 * (3 - i)) for i in range(4)]
    finished = []
    results = run_jobs(_slow_square, jobs, workers=2, on_result=lambda i, r: finished.append(i))
    assert results == [0, 1, 4, 9]
    assert finished != [0, 1, 2, 3] and sorted(finished) == [0, 1, 2, 3]
    assert run_jobs(operator.mul, [(2, 3), (4, 5)]) == [6, 20]


def _fail_on_zero(x: int) -> int:
    if x == 0:
        raise ValueError("job zero failed")
    time.sleep(0.2)
    return x


def test_a_failing_job_raises_and_cancels_the_queue():
    finished = []
    with pytest.raises(ValueError, match="job zero failed"):
        run_jobs(
            _fail_on_zero,
            [(i,) for i in range(20)],
            workers=2,
            on_result=lambda i, r: finished.append(i),
        )
    assert len(finished) < 19  # the queued jobs were cancelled, not run and thrown away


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
    chunked = evaluate("bot_env/Scenario1-v0", agents, **{**kwargs, "chunk": 2})
    assert _comparable(chunked) == _comparable(serial)  # how seeds are split does not matter
    pytest.importorskip("ray")
    on_ray = evaluate("bot_env/Scenario1-v0", agents, workers=2, backend="ray", **kwargs)
    assert _comparable(on_ray) == _comparable(serial)
