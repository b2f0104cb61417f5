"""The agent-env seam: what an agent may read of a step, as a :class:`DecisionView`.

An ``info`` has *decision keys* (:data:`DECISION_KEYS`, the carrier's own knowledge) and
scoring keys (computed from the truth, as the reward is). :func:`decision_view` keeps only the
former, as read-only copies (also after unpickling). Loops that pass no ``info`` ask the env:
``env.decision_view()`` also holds the raw ``observation``; docs/architecture.md lists the ways
through wrappers and vector envs.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np

#: info keys an agent may decide from (the carrier's own knowledge at that time)
DECISION_KEYS = (
    "action_mask",  # (n_actions,) bool: feasible moves for the next step
    "carrier_position",  # (3,) m
    "time_index",  # int: index of the present time, prefix included
    "steps_remaining",  # int: controlled steps left
    "detected",  # (K,) bool: which targets the carrier detected at this time
    "belief_mean",  # (K, 4) (x, vx, y, vy): the known state, or the TMA mean (0 if none yet)
    "belief_cov",  # (K, 4, 4): 0 for a known state, the TMA covariance (identity if none)
    "belief_known",  # (K,) bool: the target has an estimate
    "tma_mean",  # (K, 5) with f0, NaN before the track starts (TMA scenarios only)
    "tma_cov",  # (K, 5, 5)
    "tma_initialized",  # (K,) bool
)
#: the key of the raw observation in an env's view (``env.decision_view()``)
OBSERVATION_KEY = "observation"


def _frozen(value: Any) -> Any:
    """A read-only copy of an array (other values as they are: ints, bools)."""
    if isinstance(value, np.ndarray):
        value = value.copy()
        value.setflags(write=False)
    return value


class DecisionView(Mapping[str, Any]):
    """A read-only mapping of read-only copies: what an agent may decide from.

    Parameters
    ----------
    values : mapping
        Key -> value; arrays are copied and made read-only (again on unpickling).
    """

    __slots__ = ("_values",)

    def __init__(self, values: Mapping[str, Any]) -> None:
        self._values = {k: _frozen(v) for k, v in values.items()}

    def __getitem__(self, key: str) -> Any:
        return self._values[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def __repr__(self) -> str:
        return f"DecisionView({sorted(self._values)})"

    def __reduce__(self) -> tuple[type[DecisionView], tuple[dict[str, Any]]]:
        return (DecisionView, (dict(self._values),))

    def row(self, i: int) -> DecisionView:
        """Env ``i``'s view of a batched view (every value with a leading env axis)."""
        return DecisionView({k: v[i] for k, v in self._values.items()})


def decision_view(info: Mapping[str, Any], observation: np.ndarray | None = None) -> DecisionView:
    """The decision keys of ``info`` (and ``observation``, if given) as a :class:`DecisionView`.

    Parameters
    ----------
    info : mapping
        An ``info`` dict returned by ``BOTEnv.reset`` or ``BOTEnv.step`` (or a view).
    observation : np.ndarray, optional
        The observation returned with it, kept under :data:`OBSERVATION_KEY`.
    """
    out = {key: info[key] for key in DECISION_KEYS if key in info}
    if observation is not None:
        out[OBSERVATION_KEY] = np.asarray(observation)
    elif OBSERVATION_KEY in info:
        out[OBSERVATION_KEY] = info[OBSERVATION_KEY]
    return DecisionView(out)


__all__ = ["DECISION_KEYS", "OBSERVATION_KEY", "DecisionView", "decision_view"]
