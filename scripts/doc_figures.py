"""Regenerate the figures of the README and docs/.

    python scripts/doc_figures.py            # writes docs/figures/*.png
    python scripts/doc_figures.py --out DIR  # elsewhere

* ``tl_temperate_300Hz_src100m.png``: the README's propagation diagram (``bot field``).
* ``scenarioN_no_control.png``: one episode of each scenario (seed 0) on the nominal course
  (the zero move every step), drawn by ``bot_env.render.episode.save_episode_png``.
* ``scenario3_mdp.png``: scenario 3, seed 0, with the planner and, dashed, the clairvoyant
  oracle on the same episode (the README's figure).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym

import bot_env
from agents.cli import main as bot
from agents.experiments.evaluation import play_episode
from agents.registry import make_agent
from bot_env.render.episode import save_episode_png

OUT = Path(__file__).resolve().parent.parent / "docs" / "figures"


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--out", type=Path, default=OUT, help="folder (default: docs/figures)")
    out = parser.parse_args().out
    out.mkdir(parents=True, exist_ok=True)
    bot(
        [
            "field",
            "--ocean",
            "temperate",
            "--source-depth",
            "100",
            "--frequency",
            "300",
            "--max-range",  # the paper's Fig. 1 window (bot field's default shows 90 km x 2 km)
            "40000",
            "--max-depth",
            "1000",
            "--out",
            str(out / "tl_temperate_300Hz_src100m.png"),
        ]
    )
    for env_id, scenario in sorted(bot_env.SCENARIO_IDS.items()):
        env = gym.make(env_id)
        env.reset(seed=0)
        zero = env.unwrapped.lattice.zero_action  # type: ignore[attr-defined]
        done = False
        while not done:
            _, _, term, trunc, _ = env.step(zero)
            done = term or trunc
        record = env.unwrapped.privileged().episode_record()  # type: ignore[attr-defined]
        path = save_episode_png(record, out / f"{scenario}_no_control.png", dpi=60)
        print(f"wrote {path}")
    env = gym.make("bot_env/Scenario3-v0")
    _, record = play_episode(env, make_agent("mdp", env, 0), 0)
    _, oracle = play_episode(env, make_agent("oracle", env, 0), 0)
    path = save_episode_png(
        record,
        out / "scenario3_mdp.png",
        dpi=70,
        label="mdp",
        reference=oracle,
        reference_label="oracle",
    )
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
