"""``bot compare --reuse DIR``: take an earlier run's episodes of the pairs that did not change.

:func:`reusable_episodes` finds them, :func:`spot_check` runs the first of each pair again with
this code (the version string alone does not see a code change), :func:`record_of` is what
``run.json`` keeps and :func:`reuse_sentence` what the report says (docs/method.md).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from agents.experiments.evaluation import EpisodeResult
from agents.experiments.outputs import (
    EPISODES_FILE,
    RUN_FILE,
    EpisodeKey,
    normal_json,
    read_episodes,
    result_key,
)
from bot_env.validation import ConfigError, fail

# result fields that are measured times (they differ between runs of the same episode)
TIMING_FIELDS = frozenset(
    {
        "decision_p50_s",
        "decision_p95_s",
        "replan_p50_s",
        "replan_p95_s",
        "decision_total_s",
        "decision_max_s",
    }
)
FIELD = "reuse"


@dataclass(frozen=True)
class Reused:
    """What the folder ``source`` gives this run: ``episodes`` by key, their labels per env."""

    source: str
    episodes: dict[EpisodeKey, EpisodeResult]
    pairs: dict[str, list[str]]


def _source_run(
    source: str | Path, out: str | Path, version: str
) -> tuple[Path, dict[str, Any], dict[str, list[list[Any]]]]:
    """The folder ``source`` (resolved), its settings and ``(label, spec)`` pairs by env id."""
    folder = Path(source).resolve()
    if folder == Path(out).resolve():
        raise fail(
            FIELD,
            str(source),
            "another run's folder than --out (to finish an interrupted run, --resume)",
        )
    what = f"the folder of a `bot compare` or `bot eval` run (with {RUN_FILE} and {EPISODES_FILE})"
    try:
        stored = json.loads((folder / RUN_FILE).read_text())["settings"]
        agents = stored["agents"]
        if not isinstance(agents, dict):  # `bot eval`: one list of pairs for all its envs
            agents = {env_id: agents for env_id in stored["envs"]}
        by_env = {
            str(env_id): [[str(label), spec] for label, spec in pairs]
            for env_id, pairs in agents.items()
        }
    except (OSError, ValueError, KeyError, TypeError):
        raise fail(FIELD, str(folder), what) from None
    if not (folder / EPISODES_FILE).is_file():
        raise fail(FIELD, str(folder), what + f"; it has no {EPISODES_FILE}")
    if stored.get("version") != version:
        raise fail(
            FIELD,
            str(source),
            f"a run of this bot_env version ({version}); that folder's run used "
            f"{stored.get('version')!r}",
        )
    return folder, stored, by_env


def reusable_episodes(
    source: str | Path,
    out: str | Path,
    pairs_by_env: Mapping[str, Sequence[tuple[str, Any]]],
    digests: Mapping[str, str],
    version: str,
    seeds: range,
) -> Reused:
    """The episodes of the run folder ``source`` of pairs this run evaluates the same.

    A pair ``(env id, label)`` takes ``source``'s episodes of ``seeds`` when ``source`` ran the
    same spec under that label on that env, with the same model file (SHA-256) and bot_env
    version. ``source`` is only read (it may be a run still writing).

    Parameters
    ----------
    source : str or Path
        A ``bot compare`` / ``bot eval`` run folder (``run.json`` and ``episodes.jsonl``).
    out : str or Path
        This run's folder (refused as ``source``: ``--resume`` finishes an interrupted run).
    pairs_by_env : mapping
        This run's ``(label, spec)`` pairs per env id.
    digests : mapping
        This run's model digests (:func:`~agents.experiments.outputs.model_digests`).
    version : str
        This run's ``bot_env.__version__``.
    seeds : range
        This run's episode seeds.

    Raises
    ------
    ConfigError
        If ``source`` is ``out``, is not a run folder, has a line that is not an episode, or
        was made by another bot_env version.
    """
    folder, stored, stored_pairs = _source_run(source, out, version)
    wanted = _same_pairs(pairs_by_env, stored_pairs, stored.get("models", {}), digests)
    episodes = {
        key: r
        for key, r in read_episodes(folder / EPISODES_FILE, repair=False, field=FIELD).items()
        if key[:2] in wanted and key[2] in seeds
    }
    with_episodes = {key[:2] for key in episodes}
    pairs: dict[str, list[str]] = {}
    for env_id, env_pairs in pairs_by_env.items():  # this run's order
        for label, _ in env_pairs:
            if (env_id, label) in with_episodes:
                pairs.setdefault(env_id, []).append(label)
    return Reused(str(folder), episodes, pairs)


def _same_pairs(
    pairs_by_env: Mapping[str, Sequence[tuple[str, Any]]],
    stored_pairs: dict[str, list[list[Any]]],
    stored_digests: Mapping[str, str],
    digests: Mapping[str, str],
) -> set[tuple[str, str]]:
    """The ``(env id, label)`` pairs the stored run ran with the same spec and model file."""
    from agents.registry import parse_agent_spec

    wanted: set[tuple[str, str]] = set()
    for env_id, env_pairs in pairs_by_env.items():
        theirs = {label: spec for label, spec in stored_pairs.get(env_id, [])}
        for label, spec in normal_json({"p": list(env_pairs)})["p"]:
            if label not in theirs or theirs[label] != spec:
                continue
            parsed = parse_agent_spec(spec)
            path = parsed.path if parsed.is_rl else None
            if path is not None and stored_digests.get(path) != digests.get(path):
                continue  # the same file name, another model
            wanted.add((env_id, label))
    return wanted


def differing_fields(a: EpisodeResult, b: EpisodeResult) -> list[str]:
    """The result fields of two runs of an episode that differ, measured times aside."""

    def same(x: Any, y: Any) -> bool:
        both_nan = isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y)
        return bool(x == y or both_nan)

    da, db = asdict(a), asdict(b)
    names = [f.name for f in fields(EpisodeResult) if f.name not in TIMING_FIELDS]
    return [n for n in names if not same(da[n], db[n])]


def spot_check(
    reused: Reused,
    pairs_by_env: Mapping[str, Sequence[tuple[str, Any]]],
    evaluate: Callable[[dict[str, list[tuple[str, Any]]], int], list[EpisodeResult]],
) -> list[EpisodeKey]:
    """Run each reused pair's first episode again; refuse the reuse if any result differs.

    Parameters
    ----------
    reused : Reused
        What :func:`reusable_episodes` found.
    pairs_by_env : mapping
        This run's ``(label, spec)`` pairs per env id.
    evaluate : callable
        ``evaluate(pairs_by_env, seed)``: one episode of each pair on ``seed`` with this code.

    Returns
    -------
    list of (env id, label, seed)
        The episodes checked (all equal).

    Raises
    ------
    ConfigError
        Naming the first pair whose episode came out otherwise, its costs and differing fields.
    """
    first: dict[tuple[str, str], int] = {}
    for env_id, label, seed in sorted(reused.episodes):
        first.setdefault((env_id, label), seed)
    by_seed: dict[int, dict[str, list[tuple[str, Any]]]] = {}
    for env_id, env_pairs in pairs_by_env.items():
        for label, spec in env_pairs:
            if (env_id, label) in first:
                seed = first[(env_id, label)]
                by_seed.setdefault(seed, {}).setdefault(env_id, []).append((label, spec))
    checked = []
    for seed, pairs in sorted(by_seed.items()):
        for now in evaluate(pairs, seed):
            key = result_key(now)
            then = reused.episodes[key]
            diff = differing_fields(then, now)
            if diff:
                raise ConfigError(
                    f"{FIELD}: got {reused.source!r}, whose episode of {key[1]} on {key[0]} "
                    f"(seed {key[2]}) this code runs otherwise (mean cost {then.mean_cost!r} "
                    f"there, {now.mean_cost!r} here; differing: {', '.join(diff)}): that run "
                    "was made by other code or settings; allowed: a run folder of this code "
                    "and these scenario files, or no --reuse"
                )
            checked.append(key)
    return checked


def record_of(reused: Reused, copied: int, checked: Sequence[EpisodeKey]) -> dict[str, Any]:
    """What ``run.json`` keeps of one ``--reuse``: the folder, pairs, episodes copied, checks."""
    return {
        "from": reused.source,
        "pairs": reused.pairs,
        "episodes": copied,
        "checked": [list(k) for k in checked],
    }


def reuse_sentence(records: Sequence[Mapping[str, Any]], n_pairs: int) -> str:
    """The report header's account of the episodes a run took from others ('' if none)."""
    records = [r for r in records if r.get("episodes", 0) > 0]
    if not records:
        return ""
    pairs = {(e, label) for r in records for e, labels in r["pairs"].items() for label in labels}
    by_env: dict[str, list[str]] = {}
    for e, label in sorted(pairs):
        by_env.setdefault(e, []).append(label)
    which = "; ".join(f"{e.split('/')[-1]}: {', '.join(ls)}" for e, ls in by_env.items())
    sources = ", ".join(f"`{r['from']}`" for r in records)
    n = sum(int(r["episodes"]) for r in records)
    checks = sum(len(r.get("checked", [])) for r in records)
    return (
        f"Reused: {n} episodes of {len(pairs)} of the {n_pairs} (scenario, agent) pairs were "
        f"taken from the earlier run {sources} (`--reuse`: the same agent spec, model file "
        f"and bot_env version), not run again ({which}). {checks} of them (the first of each "
        "pair) were run again with this code and gave the same results, bit for bit; the "
        "taken episodes keep the times measured in that run, under its machine's load."
    )
