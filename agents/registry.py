"""Agents by name and options: the one table the CLI, experiment files and scripts use.

An *agent spec* is one of

* a name: ``"mdp"``, ``"greedy"``, ... (:data:`AGENTS`), or a preset (:data:`PRESETS`:
  ``"mdp_paper"`` is ``{"name": "mdp", "mode": "paper"}``);
* a trained RL model: ``"ALGO:PATH"`` (``"ppo:models/ppo/bot_env_Scenario1-v0/0.zip"``);
* a mapping ``{"name": NAME, "label": LABEL, **options}``: the options go to the agent
  (``{"name": "mdp", "mode": "paper", "horizon": 10}``; an RL model is
  ``{"name": "ppo", "path": PATH}``), and ``label`` names its rows in tables (default: the name
  and the options, ``mdp(horizon=10,mode=paper)``). Experiment YAML takes the same mappings.

An RL model is checked when it is built (:mod:`agents.rl.model_loading`); the option
``"normalize": false`` (``bot eval --no-normalize``) evaluates it on raw observations, with the
default label ``ppo:PATH(normalize=False)``.

Unknown names and options are errors that name the field and list what is allowed.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym

from agents.base import Agent, NoControl, RandomFeasible
from agents.baselines import (
    BestFixedDepth,
    BestOpenLoop,
    CertaintyEquivalentMPC,
    ClairvoyantOracle,
    Greedy,
)
from agents.planning.planner import PlannerConfig, QuantizedMDPPlanner
from agents.rl.algorithms import ALGOS, canonical_algo
from bot_env.validation import ConfigError, fail

ORACLE_AGENT = "oracle"
PRESENT_STATE_AGENT = "mdp_present"  # the planner given the true present state (privileged)
#: agents that read the truth: bounds and references, never candidates in a comparison
PRIVILEGED_AGENTS = (ORACLE_AGENT, PRESENT_STATE_AGENT)
REFERENCE_AGENT = "mdp"
PLANNER_OPTIONS = tuple(PlannerConfig.__dataclass_fields__)


@dataclass(frozen=True)
class AgentEntry:
    """How to build one named agent: its factory and the options it takes."""

    build: Callable[..., Agent]
    options: tuple[str, ...] = ()


def _planner(env: gym.Env, seed: int, **options: Any) -> Agent:
    return QuantizedMDPPlanner(env, seed, PlannerConfig.from_dict(options, "mdp"))


def _present_state_planner(env: gym.Env, seed: int, **options: Any) -> Agent:
    from agents.planning.present_state import KnownPresentStatePlanner

    return KnownPresentStatePlanner(
        env, seed, PlannerConfig.from_dict(options, PRESENT_STATE_AGENT)
    )


def _rollout(env: gym.Env, seed: int, **options: Any) -> Agent:
    from agents.planning.rollout import RolloutPlanner

    return RolloutPlanner(env, seed, **options)


AGENTS: dict[str, AgentEntry] = {
    "no_control": AgentEntry(NoControl),
    "random": AgentEntry(RandomFeasible),
    "greedy": AgentEntry(Greedy, ("n_samples",)),
    "best_fixed_depth": AgentEntry(BestFixedDepth, ("n_samples",)),
    "ce_mpc": AgentEntry(CertaintyEquivalentMPC, ("max_horizon",)),
    "open_loop": AgentEntry(BestOpenLoop, ("n_samples",)),
    "mdp": AgentEntry(_planner, PLANNER_OPTIONS),
    "rollout": AgentEntry(_rollout, ("base", "n_samples", "model", "margin")),
    ORACLE_AGENT: AgentEntry(ClairvoyantOracle),  # privileged: knows the true future
    PRESENT_STATE_AGENT: AgentEntry(
        _present_state_planner, PLANNER_OPTIONS
    ),  # privileged: the present
}
#: named option sets: a preset is written like an agent name
PRESETS: dict[str, dict[str, Any]] = {
    "mdp_paper": {"name": "mdp", "mode": "paper"},  # Algorithms 3-4 as written
    "mdp_window": {"name": "mdp", "mode": "improved", "terminal": "none"},  # no terminal value
    "mdp_terminal": {"name": "mdp", "mode": "improved", "terminal": "open_loop"},
    "mdp_olfc": {"name": "mdp", "mode": "olfc"},  # open-loop feedback
}


@dataclass(frozen=True)
class AgentSpec:
    """A parsed agent spec: what to build and what to call it."""

    name: str
    label: str
    options: dict[str, Any] = field(default_factory=dict)
    path: str | None = None  # RL models

    @property
    def is_rl(self) -> bool:
        """True for a trained RL model."""
        return self.name in ALGOS


def agent_names() -> list[str]:
    """Every name :func:`make_agent` accepts (agents and presets; RL models are ALGO:PATH)."""
    return sorted([*AGENTS, *PRESETS])


def _allowed() -> str:
    return (
        f"one of {agent_names()}, ALGO:PATH with ALGO in {list(ALGOS)} (or rl-zoo3's "
        "ppo_lstm, ppo_mask), or a mapping with 'name'"
    )


def parse_agent_spec(spec: Any, field_name: str = "agent") -> AgentSpec:
    """Parse and check an agent spec (see the module docstring); nothing is built."""
    if isinstance(spec, AgentSpec):
        return spec
    if isinstance(spec, str):
        if ":" in spec:
            algo, path = spec.split(":", 1)
            algo = canonical_algo(algo)  # rl-zoo3's ppo_lstm, ppo_mask: ours
            if algo not in ALGOS or not path:
                raise fail(field_name, spec, f"ALGO:PATH with ALGO in {list(ALGOS)}")
            return AgentSpec(algo, spec, path=path)
        if spec in PRESETS:
            return _from_mapping({**PRESETS[spec], "label": spec}, field_name)
        if spec in AGENTS:
            return AgentSpec(spec, spec)
        raise fail(field_name, spec, _allowed())
    if isinstance(spec, Mapping):
        return _from_mapping(spec, field_name)
    raise fail(field_name, spec, _allowed())


def _from_mapping(spec: Mapping[str, Any], field_name: str) -> AgentSpec:
    d = dict(spec)
    name = d.pop("name", None)
    label = d.pop("label", None)
    if name in PRESETS:
        preset = dict(PRESETS[name])
        if label is None and not d:  # the preset as it is: its own name
            label = name
        name = preset.pop("name")
        d = {**preset, **d}
    name = canonical_algo(name)  # rl-zoo3's ppo_lstm, ppo_mask: ours
    if name in ALGOS:
        path = d.pop("path", None)
        normalize = d.pop("normalize", True)
        if not isinstance(path, str) or not path or d:
            expected = "{'name': ALGO, 'path': MODEL_ZIP} (and optionally 'normalize', 'label')"
            raise fail(f"{field_name}.{name}", dict(spec), expected)
        if not isinstance(normalize, bool):
            raise fail(f"{field_name}.{name}.normalize", normalize, "true or false")
        options = {} if normalize else {"normalize": False}
        default = f"{name}:{path}" + ("" if normalize else "(normalize=False)")
        return AgentSpec(name, str(label or default), options, path=path)
    if name not in AGENTS:
        raise fail(f"{field_name}.name", name, _allowed())
    allowed = AGENTS[name].options
    unknown = sorted(set(d) - set(allowed))
    if unknown:
        expected = f"options from {list(allowed)}" if allowed else "no options"
        raise fail(f"{field_name}.{name}", unknown, expected)
    if label is None:
        label = name + ("(" + ",".join(f"{k}={d[k]}" for k in sorted(d)) + ")" if d else "")
    if not isinstance(label, str) or not label:
        raise fail(f"{field_name}.label", label, "a non-empty string")
    return AgentSpec(name, label, d)


def make_agent(spec: Any, env: gym.Env, seed: int = 0) -> Agent:
    """Build an agent from its spec (see the module docstring) for ``env``.

    Parameters
    ----------
    spec : str, mapping or AgentSpec
        The agent.
    env : gym.Env
        The env it will act in (wrappers allowed); only the privileged agents
        (:data:`PRIVILEGED_AGENTS`) keep the env itself.
    seed : int
        Seed of the agent's own randomness.

    Returns
    -------
    Agent
        With ``agent.name`` set to the spec's label (for ``ALGO:PATH``, that string).
    """
    parsed = parse_agent_spec(spec)
    if parsed.is_rl:
        from agents.rl.policy import RLAgent

        assert parsed.path is not None
        agent: Agent = RLAgent(env, parsed.path, parsed.name, seed, **parsed.options)
    else:
        entry = AGENTS[parsed.name]
        try:
            agent = entry.build(env, seed, **parsed.options)
        except TypeError as err:  # an option of the wrong kind
            raise ConfigError(f"agent {parsed.label}: {err}") from None
    agent.name = parsed.label
    return agent
