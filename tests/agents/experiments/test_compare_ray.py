"""``bot compare`` on Ray: the same episodes as on local processes.

A comparison's episodes depend only on their seeds (docs/method.md), so a local Ray (2 CPUs)
must write the episode results that two local processes write, field for field but the wall
times (docs/cluster.md runs the same check on every classical agent, and shows the errors
for a cluster that is not there or refuses the client's token).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import pytest

from agents.experiments.compare import run_compare
from agents.experiments.experiment import load_experiment
from agents.experiments.outputs import EPISODES_FILE, read_episodes
from agents.experiments.reuse import TIMING_FIELDS  # the measured wall times

ray = pytest.importorskip("ray")


EXPERIMENT = """\
envs: [bot_env/Scenario1-v0]
agents: [greedy, best_fixed_depth, oracle]
reference: greedy
seed: 7
episodes: 3
media: {agent: greedy, seed: 7, animations: false}
"""


def _episodes(folder: Path) -> dict:
    """The run's episodes, keyed (env, agent, seed), without wall times; NaN as a string."""
    out = {}
    for key, result in read_episodes(folder / EPISODES_FILE, repair=False).items():
        out[key] = {
            k: "nan" if isinstance(v, float) and math.isnan(v) else v
            for k, v in dataclasses.asdict(result).items()
            if k not in TIMING_FIELDS
        }
    return out


def _compare(tmp_path: Path, backend: str) -> dict:
    path = tmp_path / "exp.yaml"
    path.write_text(EXPERIMENT)
    out = tmp_path / backend
    run_compare(
        load_experiment(path),
        out,
        workers=2,
        backend=backend,
        use_rl=False,
        animations=False,
        progress=False,
    )
    return _episodes(out)


@pytest.mark.slow
def test_a_comparison_on_ray_has_the_local_backends_episodes(tmp_path):
    assert not ray.is_initialized()
    local = _compare(tmp_path, "local")
    on_ray = _compare(tmp_path, "ray")
    assert not ray.is_initialized()  # the Ray started for the comparison was shut down
    assert len(local) == 9 and {k[1] for k in local} == {"greedy", "best_fixed_depth", "oracle"}
    assert len({v["mean_cost"] for v in local.values()}) > 3  # not a degenerate sweep
    assert on_ray.keys() == local.keys()
    for key in local:
        assert json.dumps(on_ray[key]) == json.dumps(local[key]), key
