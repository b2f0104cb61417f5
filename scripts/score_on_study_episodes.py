r"""Score agents on a tuning study's own held-out episodes, beside the study's trials.

    python scripts/score_on_study_episodes.py docs/tuning/maskable_ppo/bot_env_Scenario3-v0 \
        --agent maskable_ppo:models/maskable_ppo/bot_env_Scenario3-v0/0.zip \
        --agent open_loop --agent oracle [--workers 2]

A study scores every trial's final policy on the same held-out episodes (``study.json``:
``seeds.evaluation``, the env and its overrides); this runs other agents — e.g. models trained
for 10x the study's budget with one trial's values — on exactly those episodes, so their mean
cost reads against the trials' values in ``trials.csv``. Prints each agent's mean cost per
step (dB, ± 95% CI) and each agent's paired difference against the first one. (``bot eval``
refuses these seeds for a model whose training run evaluated on them, since a comparison must
not score a model on episodes it was selected on; here that is the point: to compare with the
trials on their own episodes.)
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import bot_env  # noqa: E402, F401
from agents.experiments.evaluation import run_evaluation  # noqa: E402
from agents.experiments.statistics import summarize  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("study", type=Path, help="a study's folder (with study.json)")
    parser.add_argument("--agent", action="append", required=True, help="agent spec (repeat)")
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args()
    record = args.study / "study.json"
    if not record.is_file():
        raise SystemExit(f"study: got {args.study}; allowed: a study folder with study.json")
    info = json.loads(record.read_text())
    first, last = info["seeds"]["evaluation"]
    env_id = info["env"]
    pairs = [(spec, spec) for spec in args.agent]
    evaluation = run_evaluation(
        {env_id: pairs},
        last - first + 1,
        first,
        env_kwargs=info.get("env_kwargs") or None,
        workers=args.workers,
        progress=False,
    )
    rows = {r["agent"]: r for r in summarize(evaluation.results, reference=args.agent[0])}
    print(f"{env_id}, the study's {last - first + 1} held-out episodes (seeds {first}-{last})")
    print(f"best trial of the study: {info['best']['number']}, {info['best']['value']:.3f} dB")
    for spec in args.agent:
        r = rows[spec]
        line = f"  {spec:80s} {r['cost']:7.3f} ± {r['cost_ci']:.3f}"
        if "vs_reference" in r:
            line += f"   vs the first: {r['vs_reference']:+.3f} ± {r['vs_reference_ci']:.3f}"
        print(line)


if __name__ == "__main__":
    main()
