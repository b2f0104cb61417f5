"""Experiment files: which envs, agents, RL models and seeds a comparison runs.

``configs/experiments/paper.yaml`` is the paper's comparison; a user's file with the same keys
works the same way (``bot compare --config mine.yaml``; unknown keys are errors). Agents are
agent specs (:mod:`agents.registry`), e.g. ``mdp`` or ``{name: mdp, horizon: 10, label: mdp_h10}``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from agents.registry import ORACLE_AGENT, parse_agent_spec
from agents.rl.algorithms import ALGOS, RL_VARIANTS, canonical_algo, variant_algo
from bot_env.paths import config_dir
from bot_env.registration import check_env_ids
from bot_env.validation import ConfigError, as_int, check_keys, fail

# GIF palette of the report's animations (``media.colors``): smaller than ``bot render``'s
# 64 (bot_env.render.animation.DEFAULT_COLORS) to keep the embedded GIFs a few hundred KB.
REPORT_GIF_COLORS = 32


@dataclass(frozen=True)
class MediaConfig:
    """The episode figure and animation of each scenario in the report."""

    agent: str  # label of one of the experiment's agents
    seed: int
    animations: bool
    fps: int
    every: int
    colors: int


@dataclass(frozen=True)
class ExperimentConfig:
    """A comparison experiment (see ``configs/experiments/paper.yaml`` for the meaning).

    ``agents`` holds agent specs (names or mappings) and ``labels`` their row labels, in order.
    """

    envs: tuple[str, ...]
    agents: tuple[Any, ...]
    labels: tuple[str, ...]
    rl_models: Path | None
    rl_algos: tuple[str, ...]
    seed: int
    episodes: int
    quick_episodes: int
    reference: str
    media: MediaConfig
    source: str
    also_against: tuple[str, ...] = ()  # more agents every agent is paired against


def experiment_path(path: str | Path | None) -> Path:
    """The file of an experiment: a path, or a name in ``configs/experiments``."""
    if path is None:
        path = "paper"
    p = Path(path)
    if not p.exists() and p.suffix == "" and (config_dir() / "experiments" / f"{p}.yaml").exists():
        p = config_dir() / "experiments" / f"{p}.yaml"
    if not p.exists():
        shipped = sorted(q.stem for q in (config_dir() / "experiments").glob("*.yaml"))
        raise fail("config", str(path), f"an experiment YAML file or one of {shipped}")
    return p


def no_duplicates(items: Sequence[str], field: str) -> None:
    """Raise a ConfigError naming ``field`` if an entry is repeated."""
    repeated = sorted({x for x in items if list(items).count(x) > 1})
    if repeated:
        raise fail(field, list(items), f"each entry once (repeated: {repeated})")


def _parse_agents(agents: Any) -> tuple[tuple[Any, ...], tuple[str, ...]]:
    if not isinstance(agents, list) or not agents:
        raise fail("experiment.agents", agents, "a list of agent names or {name: ...} mappings")
    labels = tuple(
        parse_agent_spec(a, f"experiment.agents[{i}]").label for i, a in enumerate(agents)
    )
    no_duplicates(labels, "experiment.agents")
    if ORACLE_AGENT not in labels:
        raise fail(
            "experiment.agents", list(labels), f"a list that includes {ORACLE_AGENT!r} (regrets)"
        )
    return tuple(agents), labels


def _parse_rl(spec: Any) -> tuple[Path | None, tuple[str, ...]]:
    rl = check_keys(spec or {}, "experiment.rl", optional=["models", "algos"])
    algos = rl.get("algos", [])
    if isinstance(algos, list):  # rl-zoo3's ppo_lstm, ppo_mask: ours
        algos = [canonical_algo(a) for a in algos]
    if not isinstance(algos, list):
        raise fail("experiment.rl.algos", algos, f"a list from {list(ALGOS) + list(RL_VARIANTS)}")
    for a in algos:  # an algorithm, or a variant (a row of its own: maskable_ppo_planner)
        if not isinstance(a, str):
            raise fail("experiment.rl.algos", a, f"one of {list(ALGOS) + list(RL_VARIANTS)}")
        variant_algo(a, "experiment.rl.algos")
    no_duplicates(algos, "experiment.rl.algos")
    if algos and "models" not in rl:
        raise ConfigError(
            f"experiment.rl: algos {algos} given without `models`; allowed: a models folder "
            "with a manifest.json, or no rl section"
        )
    return (Path(str(rl["models"])) if algos else None), tuple(algos)


def _parse_media(spec: Any, labels: Sequence[str], reference: str, seed: int) -> MediaConfig:
    media = check_keys(
        spec or {},
        "experiment.media",
        optional=["agent", "seed", "animations", "fps", "every", "colors"],
    )
    agent = media.get("agent", reference)
    if agent not in labels:
        raise fail("experiment.media.agent", agent, f"one of the agents {list(labels)}")
    animations = media.get("animations", True)
    if not isinstance(animations, bool):
        raise fail("experiment.media.animations", animations, "true or false")
    return MediaConfig(
        agent=agent,
        seed=as_int(media.get("seed", seed), "experiment.media.seed", ge=0),
        animations=animations,
        fps=as_int(media.get("fps", 4), "experiment.media.fps", ge=1, le=50),
        every=as_int(media.get("every", 1), "experiment.media.every", ge=1),
        colors=as_int(
            media.get("colors", REPORT_GIF_COLORS), "experiment.media.colors", ge=2, le=255
        ),
    )


def load_experiment(path: str | Path | None = None) -> ExperimentConfig:
    """Read and validate an experiment YAML (a path, or a name in ``configs/experiments``)."""
    p = experiment_path(path)
    try:
        raw = yaml.safe_load(p.read_text())
    except yaml.YAMLError as err:
        raise ConfigError(f"config: {p} is not valid YAML ({err})") from None
    d = check_keys(
        raw,
        "experiment",
        required=["envs", "agents", "seed", "episodes"],
        optional=["rl", "quick_episodes", "reference", "also_against", "media"],
    )
    envs = check_env_ids(d["envs"], "experiment.envs")
    agents, labels = _parse_agents(d["agents"])
    rl_models, rl_algos = _parse_rl(d.get("rl"))
    reference = d.get("reference", "mdp")
    if reference not in labels:
        raise fail("experiment.reference", reference, f"one of the agents {list(labels)}")
    also_against = d.get("also_against", [])
    others = [a for a in labels if a != reference]
    if not isinstance(also_against, list) or not all(a in others for a in also_against):
        raise fail(
            "experiment.also_against",
            also_against,
            f"a list of agents other than the reference {reference!r}, each one of {others}",
        )
    seed = as_int(d["seed"], "experiment.seed", ge=0)
    return ExperimentConfig(
        envs=tuple(envs),
        agents=agents,
        labels=labels,
        rl_models=rl_models,
        rl_algos=rl_algos,
        seed=seed,
        episodes=as_int(d["episodes"], "experiment.episodes", ge=1),
        quick_episodes=as_int(d.get("quick_episodes", 5), "experiment.quick_episodes", ge=1),
        reference=reference,
        media=_parse_media(d.get("media"), labels, reference, seed),
        source=str(p),
        also_against=tuple(also_against),
    )
