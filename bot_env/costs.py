"""Stage costs of the mission (paper sections IV.A, IV.B and IV.D).

All costs are in dB (the planner minimises them):

``detection``
    ``c = sum_k alpha_k C^W_k``, with ``C^W_k`` the TL from target k (the source) to the
    carrier; one target gives ``c = C^W`` (scenarios 1 and 3), two give the paper's
    ``alpha1 beta1 + alpha2 beta2`` (scenario 2).
``detect_and_hide``
    ``c = sum_k alpha_k C^W_k f(C^S_k)`` with ``C^S_k`` the TL from the carrier (the source)
    to target k and ``f`` the hide factor below (scenario 4).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from bot_env.validation import ConfigError, as_choice, as_float, check_keys, fail

COST_KINDS = ("detection", "detect_and_hide")


@dataclass(frozen=True)
class HideFactor:
    """``f(x) = 1`` for ``x < low``, ``epsilon`` for ``x >= high``, linear in between.

    ``a`` and ``b`` of ``f(x) = a x + b`` follow from continuity: ``f(low) = 1``,
    ``f(high) = epsilon`` (paper eq. 9).
    """

    epsilon: float = 0.1
    low_db: float = 80.0
    high_db: float = 200.0

    def __post_init__(self) -> None:
        as_float(self.epsilon, "cost.epsilon", gt=0, le=1)
        as_float(self.high_db, "cost.high_db", gt=self.low_db, unit="dB")

    @property
    def slope(self) -> float:
        """``a`` (1/dB)."""
        return (self.epsilon - 1.0) / (self.high_db - self.low_db)

    def parameters(self, active: bool = True) -> np.ndarray:
        """``(use_hide, epsilon, low_db, slope)`` (4,): the kernels' form of the factor."""
        return np.array([1.0 if active else 0.0, self.epsilon, self.low_db, self.slope])

    def __call__(self, cs_db: np.ndarray | float) -> np.ndarray:
        """``f(C^S)``: 1 below ``low_db``, ``epsilon`` above ``high_db``, linear between.

        :func:`bot_env.acoustics.kernels.hide_factors_kernel` (the cost kernels' own rule).
        """
        from bot_env.acoustics.kernels import hide_factors_kernel

        x = np.asarray(cs_db, dtype=float)
        flat = np.ascontiguousarray(x).reshape(-1)
        return hide_factors_kernel(flat, self.parameters()).reshape(x.shape)


@dataclass(frozen=True)
class CostConfig:
    """Which stage cost, with its weights.

    Attributes
    ----------
    kind : str
        ``"detection"`` or ``"detect_and_hide"``.
    weights : tuple of float
        ``alpha_k`` per target, summing to 1.
    hide : HideFactor
        Used by ``detect_and_hide``.
    """

    kind: str
    weights: tuple[float, ...]
    hide: HideFactor = HideFactor()

    @classmethod
    def from_dict(cls, spec: Any, n_targets: int, field: str = "cost") -> CostConfig:
        """Build from the scenario's ``cost:`` mapping for ``n_targets`` targets (validated)."""
        d = check_keys(
            spec, field, required=["kind"], optional=["weights", "epsilon", "low_db", "high_db"]
        )
        kind = as_choice(d["kind"], f"{field}.kind", COST_KINDS)
        weights = d.get("weights", [1.0 / n_targets] * n_targets)
        if not isinstance(weights, (list, tuple)) or len(weights) != n_targets:
            raise fail(
                f"{field}.weights", weights, f"a list of {n_targets} weights (one per target)"
            )
        w = tuple(as_float(x, f"{field}.weights[{i}]", ge=0) for i, x in enumerate(weights))
        if abs(sum(w) - 1.0) > 1e-9:
            raise ConfigError(f"{field}.weights: got {list(w)} (sum {sum(w):g}); allowed: sum to 1")
        hide_keys = {k: d[k] for k in ("epsilon", "low_db", "high_db") if k in d}
        if hide_keys and kind != "detect_and_hide":
            raise ConfigError(
                f"{field}: {sorted(hide_keys)} only apply to kind 'detect_and_hide'; "
                f"got kind {kind!r}"
            )
        hide = HideFactor(**{k: as_float(v, f"{field}.{k}") for k, v in hide_keys.items()})
        return cls(kind=kind, weights=w, hide=hide)

    def hide_parameters(self) -> np.ndarray:
        """The hide factor's ``(use_hide, epsilon, low_db, slope)`` (4,) for this cost's kind."""
        return self.hide.parameters(active=self.kind == "detect_and_hide")

    def stage_cost(self, cw_db: np.ndarray, cs_db: np.ndarray) -> np.ndarray:
        """Stage cost (dB) from per-target losses.

        :func:`bot_env.acoustics.kernels.stage_costs_kernel`: the cost the env's and the
        planner's kernels compute (``0 + term_1 + term_2 ...`` in target order).

        Parameters
        ----------
        cw_db, cs_db : np.ndarray, shape (..., K)
            TL target->carrier and carrier->target for the K targets.

        Returns
        -------
        np.ndarray, shape (...)
        """
        from bot_env.acoustics.kernels import stage_costs_kernel

        cw, cs = np.broadcast_arrays(np.asarray(cw_db, dtype=float), np.asarray(cs_db, dtype=float))
        k = cw.shape[-1]
        out = stage_costs_kernel(
            np.ascontiguousarray(cw).reshape(-1, k),
            np.ascontiguousarray(cs).reshape(-1, k),
            np.asarray(self.weights, dtype=float),
            self.hide_parameters(),
        )
        return out.reshape(cw.shape[:-1])
