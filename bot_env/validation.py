"""Validation helpers shared by every config-driven object in :mod:`bot_env`.

Every error raised here is a :class:`ConfigError` whose message names the field (a dotted path
such as ``ocean.seabed.density``), the bad value and what is allowed.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np


class ConfigError(ValueError):
    """A configuration value is missing, unknown, of the wrong type or out of range."""


def fail(field: str, value: Any, allowed: str) -> ConfigError:
    """Build the standard error message: ``field: got VALUE; allowed: ALLOWED``."""
    return ConfigError(f"{field}: got {value!r}; allowed: {allowed}")


def check_keys(
    mapping: Any, field: str, *, required: Iterable[str] = (), optional: Iterable[str] = ()
) -> dict[str, Any]:
    """Check that ``mapping`` is a mapping with exactly the allowed keys.

    Parameters
    ----------
    mapping : Any
        The object read from YAML (or given by the user).
    field : str
        Dotted path of this mapping, used in messages.
    required, optional : iterable of str
        Keys that must / may be present.

    Returns
    -------
    dict
        A shallow copy of the mapping.
    """
    if not isinstance(mapping, Mapping):
        raise fail(field, mapping, "a mapping (YAML dictionary)")
    required = list(required)
    allowed = set(required) | set(optional)
    unknown = sorted(str(k) for k in mapping if k not in allowed)
    if unknown:
        raise ConfigError(f"{field}: unknown key(s) {unknown}; allowed keys: {sorted(allowed)}")
    missing = [k for k in required if k not in mapping]
    if missing:
        raise ConfigError(f"{field}: missing required key(s) {missing}")
    return dict(mapping)


def as_float(
    value: Any,
    field: str,
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    unit: str = "",
) -> float:
    """Convert ``value`` to a finite float and check its bounds.

    Raises
    ------
    ConfigError
        If the value is not a real number, not finite, or outside the bounds.
    """
    limits = ((">", gt), (">=", ge), ("<", lt), ("<=", le))
    bounds = [f"{op} {bound:g}" for op, bound in limits if bound is not None]
    allowed = "a finite number" + (" " + " and ".join(bounds) if bounds else "")
    if unit:
        allowed += f" ({unit})"
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise fail(field, value, allowed)
    x = float(value)
    if not math.isfinite(x):
        raise fail(field, value, allowed)
    if (
        (gt is not None and not x > gt)
        or (ge is not None and not x >= ge)
        or (lt is not None and not x < lt)
        or (le is not None and not x <= le)
    ):
        raise fail(field, value, allowed)
    return x


def as_int(value: Any, field: str, *, ge: int | None = None, le: int | None = None) -> int:
    """Convert ``value`` to a Python int and check its bounds.

    The rule for every integer field: an ``int``, a NumPy integer or an *integral* float
    (``8.0``, returned as the int ``8``) is accepted; a non-integral or non-finite float (never
    truncated), a boolean and a string (``"8"``) are errors.
    """
    bounds = [f"{op} {bound}" for op, bound in ((">=", ge), ("<=", le)) if bound is not None]
    allowed = "an integer" + (" " + " and ".join(bounds) if bounds else "")
    if isinstance(value, (bool, np.bool_)):
        raise fail(field, value, allowed)
    if isinstance(value, (float, np.floating)):
        if not float(value).is_integer():  # also False for NaN and inf
            raise fail(field, value, allowed + " (an integral number; never truncated)")
        value = int(value)
    if not isinstance(value, (int, np.integer)):
        raise fail(field, value, allowed)
    x = int(value)
    if (ge is not None and x < ge) or (le is not None and x > le):
        raise fail(field, value, allowed)
    return x


def as_str(value: Any, field: str, *, allowed: str = "a non-empty string") -> str:
    """Check that ``value`` is a non-empty string (after stripping blanks) and return it."""
    if not isinstance(value, str) or not value.strip():
        raise fail(field, value, allowed)
    return value


def as_choice(value: Any, field: str, choices: Iterable[str]) -> str:
    """Check that ``value`` is one of the allowed strings."""
    choices = list(choices)
    if not isinstance(value, str) or value not in choices:
        raise fail(field, value, f"one of {choices}")
    return value


def _check_numbers(value: Any, field: str, ndim: int) -> None:
    """Raise unless ``value`` is a (nested) list of real numbers: no string, boolean or None.

    ``np.asarray(..., dtype=float)`` alone would turn ``"0.0"`` into 0.0 and ``True`` into 1.0.
    """
    allowed = f"a {ndim}-D list of numbers (not strings or booleans)"
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "iuf":
            raise fail(field, value.tolist(), allowed)
        return
    if isinstance(value, (list, tuple)):
        for i, item in enumerate(value):
            _check_numbers(item, f"{field}[{i}]", ndim)
        return
    if isinstance(value, (bool, np.bool_)) or not isinstance(
        value, (int, float, np.integer, np.floating)
    ):
        raise fail(field, value, "a number (not a string or a boolean)")


def as_float_array(
    value: Any,
    field: str,
    *,
    ndim: int = 1,
    min_len: int = 1,
    max_abs: float | None = None,
    unit: str = "",
) -> np.ndarray:
    """Convert a list (or array) of numbers to a finite float64 array of the given dimension.

    Every entry must be a real number: a string (``"0.0"``), a boolean (``True``) or None is
    an error naming its index, never converted. ``max_abs`` bounds every entry's magnitude.
    """
    if not isinstance(value, (list, tuple, np.ndarray)):
        raise fail(field, value, f"a {ndim}-D list of numbers")
    _check_numbers(value, field, ndim)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):  # ragged nesting
        raise fail(field, value, f"a {ndim}-D list of numbers") from None
    if arr.ndim != ndim or (arr.shape[0] if arr.ndim else 0) < min_len:
        raise fail(field, value, f"a {ndim}-D list of numbers with at least {min_len} rows")
    if not np.all(np.isfinite(arr)):
        raise fail(field, value, "finite numbers only (no NaN or inf)")
    if max_abs is not None and np.any(np.abs(arr) > max_abs):
        suffix = f" ({unit})" if unit else ""
        raise fail(field, value, f"numbers of magnitude <= {max_abs:g}{suffix}")
    return arr


def to_plain(value: Any) -> Any:
    """``value`` with NumPy scalars and arrays as Python numbers and lists.

    Recursively through dicts, lists and tuples, so that it can be written as JSON or YAML.
    """
    if isinstance(value, dict):
        return {str(k): to_plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    return value
