"""Rollout over a base policy: never worse than the base, as a paired statistical fact."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from helpers import episode_cost

import bot_env  # noqa: F401
from agents.registry import make_agent
from bot_env.validation import ConfigError

SEEDS = range(1000, 1020)  # tuning seeds: below the comparison's 5000-5099


@pytest.mark.slow
def test_rollout_is_no_worse_than_best_fixed_depth_on_20_paired_seeds():
    # 15 controlled steps: long enough for the deep water (8 moves down) to pay
    env = gym.make("bot_env/Scenario3-v0", horizon_steps=15)
    rollout = {"name": "rollout", "base": "best_fixed_depth", "n_samples": 16}
    diff = np.array(
        [
            episode_cost(env, make_agent(rollout, env, s), s)
            - episode_cost(env, make_agent("best_fixed_depth", env, s), s)
            for s in SEEDS
        ]
    )
    upper = diff.mean() + 1.729 * diff.std(ddof=1) / np.sqrt(diff.size)  # one-sided 95%, t(19)
    assert upper < 0.0, (diff.mean(), upper)  # better, with 95% confidence


def test_rollout_options_and_determinism():
    env = gym.make("bot_env/Scenario3-v0", horizon_steps=3)
    with pytest.raises(ConfigError, match=r"rollout\.base"):
        make_agent({"name": "rollout", "base": "psychic"}, env)
    for base in ("best_fixed_depth", "ce", "open_loop"):
        spec = {"name": "rollout", "base": base, "n_samples": 8}
        a = episode_cost(env, make_agent(spec, env, 2), 2)
        b = episode_cost(env, make_agent(spec, env, 2), 2)
        assert a == b and np.isfinite(a)
