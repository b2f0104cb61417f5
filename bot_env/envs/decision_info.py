"""The agent-env seam: what an agent may read of a step's ``info``, and where to find it.

Every ``reset``/``step`` of a :class:`~bot_env.envs.bot_env.BOTEnv` returns ``info`` with two
kinds of keys. The *decision keys* (:data:`DECISION_KEYS`) are what the carrier knows at that
moment: its own position, the time, the feasible moves and its belief about the targets (the
known state in scenarios 1-2, the TMA posterior in 3-4). The others score the step (the cost
and its terms, the signal excess both ways, counter-detection): they are computed from the
true target states, as the reward is, and an agent must not decide from them.
:func:`decision_view` keeps only the decision keys, as read-only copies; the evaluation loop
(``agents.experiments.evaluation``) gives agents nothing else.

SB3's ``evaluate_policy`` calls ``predict(observation)`` without ``info``. So that any agent
still decides from the same information there, every env publishes a copy of its latest
(observation, decision view) through a :class:`DecisionPublisher`, and
:func:`latest_decision_info` finds the one whose observation equals a given observation, by
value, among the live publishers of this process. Publishers hold only those copies, never
the env.
"""

from __future__ import annotations

import itertools
import weakref
from collections.abc import Mapping
from types import MappingProxyType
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


def decision_view(info: Mapping[str, Any]) -> Mapping[str, Any]:
    """The decision keys of ``info`` as a read-only mapping of read-only copies.

    Parameters
    ----------
    info : mapping
        An ``info`` dict returned by ``BOTEnv.reset`` or ``BOTEnv.step``.

    Returns
    -------
    Mapping
        Only the keys of :data:`DECISION_KEYS` that ``info`` has; arrays are copies with
        ``writeable=False``, so an agent can neither see the scoring keys nor alter the env.
    """
    out: dict[str, Any] = {}
    for key in DECISION_KEYS:
        if key not in info:
            continue
        value = info[key]
        if isinstance(value, np.ndarray):
            value = value.copy()
            value.setflags(write=False)
        out[key] = value
    return MappingProxyType(out)


class DecisionPublisher:
    """What one env publishes for :func:`latest_decision_info`.

    Its latest observation and the decision view of its info, as copies: never the env
    itself, nor anything of its truth.
    """

    __slots__ = ("__weakref__", "obs", "order", "view")

    def __init__(self) -> None:
        self.obs: np.ndarray | None = None
        self.view: Mapping[str, Any] | None = None
        self.order = 0  # when it was published (a process-wide counter)

    def publish(self, obs: np.ndarray, info: Mapping[str, Any]) -> None:
        """Keep a copy of ``obs`` and the decision view of ``info``."""
        self.obs = np.array(obs, copy=True)
        self.view = decision_view(info)
        self.order = next(_PUBLICATIONS)

    def clear(self) -> None:
        """Forget the latest observation (the env was closed)."""
        self.obs = None
        self.view = None

    def state(self) -> tuple[np.ndarray, dict[str, Any]] | None:
        """A picklable copy of what is published (None if nothing is)."""
        if self.obs is None or self.view is None:
            return None
        return self.obs, dict(self.view)


_PUBLISHERS: weakref.WeakSet[DecisionPublisher] = weakref.WeakSet()
_PUBLICATIONS = itertools.count(1)


def new_publisher(state: tuple[np.ndarray, Mapping[str, Any]] | None = None) -> DecisionPublisher:
    """A registered publisher (held weakly here: it lives as long as its env holds it)."""
    pub = DecisionPublisher()
    if state is not None:
        pub.publish(*state)
    _PUBLISHERS.add(pub)
    return pub


class DecisionInfoNotFound(LookupError):
    """No live env of this process returned the given observation last."""


def latest_decision_info(observation: np.ndarray) -> Mapping[str, Any]:
    """The decision view of the env whose latest observation equals ``observation``.

    Parameters
    ----------
    observation : np.ndarray, shape (obs_dim,)
        One observation, exactly as an env returned it (not normalized).

    Several envs may have returned the same observation last with different information
    (the first observation of scenario 1 is the same in every episode, whatever its length):
    the most recently published one is taken, which in a sequential loop (SB3's
    ``evaluate_policy``: reset or step, then predict) is the env just reset or stepped.

    Raises
    ------
    DecisionInfoNotFound
        If no live env of this process returned it last (an env in a subprocess VecEnv, a
        transformed observation).
    """
    obs = np.asarray(observation)
    latest: tuple[int, Mapping[str, Any]] | None = None
    for pub in list(_PUBLISHERS):
        last_obs, view = pub.obs, pub.view
        if last_obs is None or view is None or last_obs.shape != obs.shape:
            continue
        if np.array_equal(last_obs, obs) and (latest is None or pub.order > latest[0]):
            latest = (pub.order, view)
    if latest is None:
        raise DecisionInfoNotFound(
            "observation: no bot_env env of this process returned it last; a model-based agent "
            "decides from the step's info, found through the env that produced the "
            "observation: evaluate it in this process (DummyVecEnv, not SubprocVecEnv), on "
            "raw observations (no VecNormalize), or call agent.act(observation, info)"
        )
    return latest[1]
