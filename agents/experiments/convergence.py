"""Is a learning curve flat? The convergence criterion of the RL baselines (issue 12, docs/rl.md).

A run is *converged* when the last ``tail`` share of its training budget (30%) improves its
held-out mean cost (``learning_curve.csv``) by less than ``threshold`` dB (0.1). One evaluation
is noisy, so the improvement is read off the least-squares line through every point of the
tail, ``-slope * (t_end - t_start)`` with ``t_start = (1 - tail) * t_end``, not off its two
ends; its 95% interval (Student t, ``n - 2`` degrees of freedom) says how well ``n`` points can
tell.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats

from bot_env.validation import as_float, fail

#: share of the budget the criterion looks at, and the improvement it allows (dB)
TAIL_SHARE = 0.3
FLAT_THRESHOLD_DB = 0.1


@dataclass(frozen=True)
class TailTrend:
    """The trend of a learning curve over its last ``tail`` share of training steps.

    Attributes
    ----------
    start_step, end_step : int
        The tail: training steps from ``(1 - tail) * end_step`` to the last evaluation.
    n_points : int
        Evaluations in the tail.
    improvement_db : float
        ``-slope * (end_step - start_step)``, dB per step of the mission (negative: it rises).
    ci_low_db, ci_high_db : float
        Its 95% interval (nan with fewer than 3 points).
    first_db, last_db : float
        The fitted line's cost at the tail's start and end.
    flat : bool
        ``improvement_db < threshold``.
    """

    start_step: int
    end_step: int
    n_points: int
    improvement_db: float
    ci_low_db: float
    ci_high_db: float
    first_db: float
    last_db: float
    flat: bool


def tail_trend(
    steps: Any,
    cost: Any,
    tail: float = TAIL_SHARE,
    threshold: float = FLAT_THRESHOLD_DB,
    after: float | None = None,
) -> TailTrend:
    """The least-squares trend of ``cost`` over the last ``tail`` share of ``steps``.

    Parameters
    ----------
    steps : array_like, shape (n,)
        Training steps of the evaluations, increasing.
    cost : array_like, shape (n,)
        Held-out mean cost per step (dB) at each evaluation.
    tail : float
        Share of the budget, in (0, 1].
    threshold : float
        Allowed improvement (dB), >= 0.
    after : float or None
        Fit only the evaluations after this step when it is later than the tail's start (a
        run continued with ``train_baselines.py --extend``, whose earlier points may be on
        other episodes); the improvement is still the slope over the whole tail.

    Raises
    ------
    ConfigError
        For mismatched or non-increasing steps, non-finite costs, fewer than 2 evaluations in
        the tail, or ``tail`` / ``threshold`` out of range.
    """
    tail = as_float(tail, "tail", gt=0.0, le=1.0)
    threshold = as_float(threshold, "threshold", ge=0.0, unit="dB")
    t, c = _checked_curve(steps, cost)
    end = float(t[-1])
    start = (1.0 - tail) * end
    sel = _fitted_points(t, start, tail, after)
    fit = stats.linregress(t[sel], c[sel])
    return _trend(fit, int(sel.sum()), start, end, threshold)


def _checked_curve(steps: Any, cost: Any) -> tuple[np.ndarray, np.ndarray]:
    """``steps`` and ``cost`` as float arrays: 1-D, of one shape, increasing, finite, not empty."""
    t = np.asarray(steps, dtype=float)
    c = np.asarray(cost, dtype=float)
    if t.ndim != 1 or t.shape != c.shape:
        raise fail("cost", f"shape {c.shape}", f"the shape of steps, {t.shape}, 1-D")
    if t.size and not np.all(np.diff(t) > 0):
        raise fail("steps", t.tolist()[:5], "increasing training steps")
    if not np.all(np.isfinite(c)):
        raise fail("cost", c.tolist()[:5], "finite costs (dB)")
    if t.size == 0:
        raise fail("steps", [], "at least 2 evaluations in the tail")
    return t, c


def _fitted_points(t: np.ndarray, start: float, tail: float, after: float | None) -> np.ndarray:
    """The evaluations the trend is fitted on: the tail's, or those after ``after``; >= 2."""
    sel = t >= start - 1e-9
    if after is not None and float(after) >= start:
        sel = t > float(after)
    n = int(sel.sum())
    if n < 2:
        raise fail(
            "steps",
            f"{n} evaluation(s) at or after step {start:.0f}",
            f"at least 2 evaluations in the last {tail:.0%} of the budget",
        )
    return sel


def _trend(fit: Any, n: int, start: float, end: float, threshold: float) -> TailTrend:
    """The :class:`TailTrend` of a least-squares ``fit`` of ``n`` points over ``start``-``end``."""
    span = end - start
    improvement = -float(fit.slope) * span
    if n >= 3:
        half = float(stats.t.ppf(0.975, n - 2)) * float(fit.stderr) * span
        low, high = improvement - half, improvement + half
    else:
        low = high = float("nan")
    return TailTrend(
        start_step=round(start),
        end_step=round(end),
        n_points=n,
        improvement_db=improvement,
        ci_low_db=low,
        ci_high_db=high,
        first_db=float(fit.intercept + fit.slope * start),
        last_db=float(fit.intercept + fit.slope * end),
        flat=bool(improvement < threshold),
    )
