"""The report's episode media: the figure (PNG) and the animation (GIF) of a record."""

from __future__ import annotations

import gymnasium as gym
import pytest

import bot_env  # noqa: F401  (registers the envs)
from agents.experiments.media import episode_media, media_stem

ENV_ID = "bot_env/Scenario1-v0"


@pytest.fixture(scope="module")
def records():
    from agents.experiments.evaluation import play_episode
    from agents.registry import make_agent

    env = gym.make(ENV_ID)
    _, greedy = play_episode(env, make_agent("greedy", env, 3), 3)
    _, oracle = play_episode(env, make_agent("oracle", env, 3), 3)
    return greedy, oracle


def test_episode_media_returns_the_png_and_gif_bytes(records):
    greedy, _ = records
    stem = media_stem(ENV_ID, "greedy", 3)
    out = episode_media(greedy, stem, animate=True, fps=2, every=20)
    assert set(out["files"]) == {f"{stem}.png", f"{stem}.gif"}
    assert out["files"][f"{stem}.png"][:4] == b"\x89PNG"
    assert out["files"][f"{stem}.gif"][:6] == b"GIF89a"
    assert out["mean_cost"] == pytest.approx(float(greedy.controlled_costs().mean()))


def test_episode_media_draws_the_reference_beside_the_episode(records):
    import io

    import numpy as np
    from PIL import Image

    greedy, oracle = records
    plain = episode_media(greedy, "a", animate=False, fps=2)["files"]["a.png"]
    both = episode_media(greedy, "a", animate=False, fps=2, label="greedy", reference=oracle)[
        "files"
    ]["a.png"]
    a = np.asarray(Image.open(io.BytesIO(plain)).convert("RGB"))
    b = np.asarray(Image.open(io.BytesIO(both)).convert("RGB"))
    assert a.shape == b.shape == (432, 1040, 3)  # 13 x 5.4 in at the report's 80 dpi
    assert (a != b).any(axis=2).sum() > 500  # the oracle's track, depth and cost
