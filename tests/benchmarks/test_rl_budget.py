"""benchmarks/rl_budget.py: the flatness table judges a continued run on its own points."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import load_benchmark


def _rl_budget():
    return load_benchmark("rl_budget")


def test_continued_runs_and_their_seed_mean_are_judged_after_the_continuation(capsys):
    steps = np.arange(1, 41) * 100_000.0
    per_model, curves = [], {}
    for seed in (0, 1):
        cost = 72.0 + 0.01 * seed - 1e-6 * np.minimum(steps, 3e6)
        cost[:30] += 0.8  # the first run's points: other episodes
        per_model.append(("ppo", "e", seed, steps, cost))
        for t, c in zip(steps, cost, strict=True):
            curves.setdefault(("ppo", "e"), {}).setdefault(int(t), []).append(float(c))
    after = {("ppo", "e", "0"): 3e6, ("ppo", "e", "1"): 3e6}
    rows = _rl_budget().flatness(per_model, curves, dict(after))
    by_seed = {r["seed"]: r for r in rows}
    assert set(by_seed) == {"0", "1", "mean"}
    for r in by_seed.values():
        assert r["continued_from"] == 3e6 and r["n_points"] == 10 and r["flat"]
        assert r["improvement_db"] == pytest.approx(0.0, abs=1e-9)
    plain = {r["seed"]: r for r in _rl_budget().flatness(per_model, curves)}
    assert not plain["mean"]["flat"] and plain["mean"]["continued_from"] is None
    assert "0*" in capsys.readouterr().out
