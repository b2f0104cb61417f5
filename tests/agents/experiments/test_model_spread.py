"""The spread over RL models does not depend on the order in which episodes finished."""

from __future__ import annotations

import numpy as np

from agents.experiments.compare import model_spread
from agents.experiments.evaluation import EpisodeResult


def _result(agent: str, seed: int, cost: float) -> EpisodeResult:
    nan = float("nan")
    return EpisodeResult("e", agent, seed, 10, cost, 0.5, 0.0, nan, 0.0, 0.0, nan, nan, 0, nan)


def test_model_spread_is_the_same_float_in_any_finishing_order():
    rng = np.random.default_rng(5)
    labels = ["ppo[0]", "ppo[1]", "ppo[2]"]
    costs = rng.normal(70, 3, (3, 100)) * (1 + 1e-9 * rng.random((3, 100)))
    results = [
        _result(lab, s, float(c))
        for lab, row in zip(labels, costs, strict=True)
        for s, c in enumerate(row)
    ]
    expected = float(np.std(costs.mean(axis=1), ddof=1))
    spreads = {model_spread(results, labels)}
    for _ in range(20):
        spreads.add(model_spread([results[i] for i in rng.permutation(len(results))], labels))
    assert spreads == {expected}
