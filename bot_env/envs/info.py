"""The ``info`` of a reset or step, built once for both envs from the simulator.

:func:`batched_info` gives n episodes' keys with a leading axis (decision keys from the
simulator, scoring keys from the step's ``Outcome``); :func:`single_info` one episode's.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bot_env.sim.core import Simulator
from bot_env.sim.state import Belief, Outcome

#: keys that a single env gives as Python scalars, with their type
SCALAR_KEYS: dict[str, type] = {
    "time_s": float,
    "time_index": int,
    "step": int,
    "steps_remaining": int,
    "cost": float,
    "action_replaced": bool,
    "tma_repaired": bool,
    "tma_reinitialized": bool,
    "no_feasible_move": bool,
}
#: keys that are an action index or None
ACTION_KEYS = ("requested_action", "applied_action")


def _actions(values: np.ndarray | None, n: int) -> np.ndarray:
    """int64 (n,) action indices, or an object array of None (no move: a reset)."""
    if values is None:
        return np.full(n, None, dtype=object)
    return values.copy()


def batched_info(sim: Simulator, out: Outcome, belief: Belief | None = None) -> dict[str, Any]:
    """The info keys of the episodes ``out.rows`` after their reset or step (n leading).

    ``belief``: the episodes' present belief, if the caller has it already.
    """
    sc, s, rows = sim.scenario, sim.state, out.rows
    n = rows.size
    keys = sim.decision_keys(rows, belief)
    terms: dict[str, Any] = {"C_W": out.cw, "C_S": out.cs}
    if out.hide_factor is not None:
        terms["hide_factor"] = out.hide_factor
    info: dict[str, Any] = {
        "time_s": keys["time_index"] * sc.time_step,
        "time_index": keys["time_index"],
        "step": s.controlled[rows],  # out.rows: an index array, so these are copies
        "steps_remaining": keys["steps_remaining"],
        "cost": out.cost,
        "cost_terms": terms,
        "carrier_position": keys["carrier_position"],
        "belief_mean": keys["belief_mean"],
        "belief_cov": keys["belief_cov"],
        "belief_known": keys["belief_known"],
        "signal_excess": out.signal_excess,
        "counter_signal_excess": out.counter_signal_excess,
        "detected": out.detected,
        "counter_detected": out.counter_detected,
        "action_replaced": out.replaced,
        "requested_action": _actions(out.requested, n),
        "applied_action": _actions(out.applied, n),
    }
    if sim.tma is not None:
        info["tma_mean"] = keys["tma_mean"]
        info["tma_cov"] = keys["tma_cov"]
        info["tma_initialized"] = keys["tma_initialized"]
        info["tma_repaired"] = out.tma_repaired
        info["tma_reinitialized"] = out.tma_reinitialized.any(axis=1)
        info["tma_reinitializations"] = sim.tma.reinitializations[rows]
    info["action_mask"] = keys["action_mask"]
    info["no_feasible_move"] = s.no_feasible_move[rows]
    return info


def single_info(info: dict[str, Any], j: int = 0) -> dict[str, Any]:
    """Row ``j`` of a :func:`batched_info`: one episode's info, scalars as Python values."""
    out: dict[str, Any] = {}
    for key, value in info.items():  # every step of the single env: the common cases first
        if key in SCALAR_KEYS:
            out[key] = SCALAR_KEYS[key](value[j])
        elif isinstance(value, dict):
            out[key] = single_info(value, j)
        elif key in ACTION_KEYS:
            out[key] = None if value[j] is None else int(value[j])
        else:
            out[key] = value[j]
    return out


__all__ = ["ACTION_KEYS", "SCALAR_KEYS", "batched_info", "single_info"]
