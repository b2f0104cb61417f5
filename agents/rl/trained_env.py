"""The scenario a model was trained on, from its run record's env kwargs, against an env's.

A run trained with ``--env-kwargs horizon_steps:20`` plays 20-step episodes: evaluated on the
scenario's 40, its numbers would mean something else. :func:`scenario_overrides` keeps the env
kwargs that change the scenario (not BOTEnv's own arguments: the observation features a model
was trained on are appended by its agent, :mod:`agents.rl.policy`; not the TMA filter's
``kernel``: numba's UKF equals filterpy's to ~1e-8 and training always uses numba), and
:func:`scenario_differences` compares the merged scenario mappings key by key, leaving out
:data:`NUMERICAL` too: the ``fields`` section (the TL grid and PyRAM's solver settings: how
finely the same ocean's fields are computed, not what the scenario is; a test's cheap
acoustics, a coarser grid for a quick run).
``bot eval`` applies a run's env kwargs itself and refuses ``--env-kwargs`` that differ
(:mod:`agents.cli.evaluate`); ``bot compare``, whose experiments evaluate every agent on the
scenarios as they are, refuses a model trained on another (:func:`check_trained_scenario`,
:mod:`agents.cli.compare`). ``make_agent`` does not check: tests and the rollout planner run
models on shortened episodes on purpose.
"""

from __future__ import annotations

import copy
import functools
import inspect
import json
from typing import Any

from bot_env.validation import ConfigError, to_plain

__all__ = [
    "check_trained_scenario",
    "format_kwargs",
    "scenario_differences",
    "scenario_overrides",
    "trained_scenario_name",
]

#: scenario sections that set how the fields are computed, not what the scenario is: applied
#: with a run's env kwargs, never compared
NUMERICAL = ("fields",)
#: at most this many differing keys are named in a message
_SHOWN = 3


@functools.cache
def _botenv_arguments() -> frozenset[str]:
    """BOTEnv's own keyword arguments (not scenario overrides)."""
    from bot_env.envs.bot_env import BOTEnv

    params = inspect.signature(BOTEnv.__init__).parameters
    return frozenset(n for n, p in params.items() if p.kind == p.POSITIONAL_OR_KEYWORD) - {"self"}


def _without_kernel(spec: dict[str, Any]) -> dict[str, Any]:
    """``spec`` without ``tma.kernel`` (and without a ``tma`` it leaves empty)."""
    tma = spec.get("tma")
    if not isinstance(tma, dict) or "kernel" not in tma:
        return spec
    out = dict(spec)
    rest = {k: v for k, v in tma.items() if k != "kernel"}
    if rest:
        out["tma"] = rest
    else:
        del out["tma"]
    return out


def scenario_overrides(env_kwargs: dict[str, Any] | None) -> dict[str, Any]:
    """The env kwargs that change the scenario (see the module docstring), copied."""
    own = _botenv_arguments()
    kept = {k: copy.deepcopy(v) for k, v in (env_kwargs or {}).items() if k not in own}
    return _without_kernel(kept)


@functools.lru_cache(maxsize=64)
def _merged(scenario: str, overrides_json: str) -> dict[str, Any]:
    """The scenario file's mapping with the overrides merged in, plain, as compared."""
    from bot_env.scenario.loading import deep_merge, read_scenario_dict

    spec = read_scenario_dict(scenario)
    overrides = json.loads(overrides_json)
    if overrides:
        spec = deep_merge(spec, overrides)
    return _comparable(to_plain(spec))


def _comparable(spec: dict[str, Any]) -> dict[str, Any]:
    """A merged scenario mapping as compared: without ``tma.kernel`` and :data:`NUMERICAL`."""
    return {k: v for k, v in _without_kernel(spec).items() if k not in NUMERICAL}


def _key(overrides: dict[str, Any]) -> str:
    return json.dumps(to_plain(scenario_overrides(overrides)), sort_keys=True, default=str)


def _diff(a: Any, b: Any, prefix: str, out: list[tuple[str, Any, Any]]) -> None:
    """The dotted keys where the mappings ``a`` and ``b`` differ, with both values."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in list(a) + [k for k in b if k not in a]:
            _diff(a.get(k), b.get(k), f"{prefix}{k}.", out)
    elif a != b:
        out.append((prefix[:-1], a, b))


def scenario_differences(
    scenario: str, trained: dict[str, Any] | None, other: dict[str, Any] | None
) -> list[tuple[str, Any, Any]]:
    """Where the scenario of env kwargs ``trained`` differs from that of ``other``.

    Parameters
    ----------
    scenario : str
        The scenario's name (``scenario1``) or file.
    trained : dict or None
        The env kwargs a model was trained with (a run record's).
    other : dict or None
        Env kwargs of an evaluation (None or ``{}``: the scenario as it is).

    Returns
    -------
    list of (key, trained value, other value)
        Dotted keys (``horizon_steps``, ``carrier.speed``); a value None: not set. Empty when
        the two are the same scenario (BOTEnv's own arguments, ``tma.kernel`` and
        :data:`NUMERICAL` aside).
    """
    expected = _merged(scenario, _key(trained or {}))
    actual = _merged(scenario, _key(other or {}))
    out: list[tuple[str, Any, Any]] = []
    _diff(expected, actual, "", out)
    return out


def trained_scenario_name(record: Any) -> str | None:
    """The shipped scenario a run record's env is (``scenario1``), else None."""
    from bot_env.registration import ALL_SCENARIO_IDS

    env = getattr(record, "env", None)
    if env in ALL_SCENARIO_IDS:
        return ALL_SCENARIO_IDS[env]
    return env if env in ALL_SCENARIO_IDS.values() else None


def format_kwargs(kwargs: dict[str, Any]) -> str:
    """Env kwargs as ``--env-kwargs`` takes them: ``horizon_steps:20 tma:{...}``."""
    return " ".join(f"{k}:{json.dumps(to_plain(v))}" for k, v in kwargs.items()) or "(none)"


def describe(differences: list[tuple[str, Any, Any]], theirs: str, ours: str) -> str:
    """The first differences as ``horizon_steps 20 (theirs) against 40 (ours)``."""
    shown = [
        f"{key} {json.dumps(a, default=str)} ({theirs}) against {json.dumps(b, default=str)} "
        f"({ours})"
        for key, a, b in differences[:_SHOWN]
    ]
    more = len(differences) - _SHOWN
    return "; ".join(shown) + (f"; and {more} more" if more > 0 else "")


def check_trained_scenario(
    record: Any, label: str, env_kwargs: dict[str, Any] | None, field: str, allowed: str
) -> None:
    """A model with a run record must be evaluated on the scenario it was trained on.

    Parameters
    ----------
    record : RunRecord or None
        The model's run record (None, or an env that is not a shipped scenario: not checked).
    label : str
        How the message names the model (``ppo[0]``, ``ppo:PATH``).
    env_kwargs : dict or None
        The env kwargs of the evaluation (None: the scenario as it is).
    field : str
        The option or config field the message names.
    allowed : str
        What the message says is allowed.

    Raises
    ------
    ConfigError
        One line naming ``field``, the model, its run record, the differing keys and both
        values.
    """
    name = trained_scenario_name(record)
    if record is None or name is None:
        return
    differences = scenario_differences(name, record.env_kwargs, env_kwargs)
    if differences:
        kwargs = format_kwargs(scenario_overrides(record.env_kwargs))
        raise ConfigError(
            f"{field}: {label} was trained on {record.env} with env kwargs {kwargs} (run record "
            f"{record.source}), not on the scenario it would be evaluated on: "
            f"{describe(differences, 'trained', 'evaluation')}; allowed: {allowed}"
        )
