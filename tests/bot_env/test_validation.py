"""The shared validation helpers: one rule per kind of value (docs/validation.md)."""

import numpy as np
import pytest

from bot_env.validation import ConfigError, as_float, as_float_array, as_int, as_str


@pytest.mark.parametrize("value", [8, np.int64(8), 8.0, np.float32(8.0)])
def test_as_int_accepts_integers_and_integral_floats_as_int(value):
    out = as_int(value, "solver.pade_terms", ge=1, le=12)
    assert out == 8
    assert type(out) is int  # never a float downstream (PyRAM's np=8.0 failed)


@pytest.mark.parametrize(
    "value", [2.5, True, False, np.bool_(True), "8", None, float("nan"), float("inf"), [8]]
)
def test_as_int_rejects_non_integers(value):
    with pytest.raises(ConfigError, match=r"^f: got .*; allowed: an integer"):
        as_int(value, "f")


def test_as_int_bounds_name_the_field():
    with pytest.raises(ConfigError, match=r"^n: got 13; allowed: an integer >= 1 and <= 12$"):
        as_int(13, "n", ge=1, le=12)


@pytest.mark.parametrize("value", ["0.0", True, None, [1.0], float("nan")])
def test_as_float_rejects_strings_booleans_and_non_finite(value):
    with pytest.raises(ConfigError, match=r"^x: got "):
        as_float(value, "x")


@pytest.mark.parametrize(
    ("value", "where"),
    [
        (["0.0", 0.0, 300.0], r"p\[0\]: got '0\.0'"),
        ([0.0, True, 300.0], r"p\[1\]: got True"),
        ([0.0, 0.0, None], r"p\[2\]: got None"),
        (np.array([True, False, True]), r"p: got \[True, False, True\]"),
        ("0, 0, 300", r"p: got '0, 0, 300'"),
        (300.0, r"p: got 300\.0"),
    ],
)
def test_numeric_lists_reject_strings_and_booleans(value, where):
    """np.asarray(dtype=float) alone turned "0.0" into 0.0 and True into 1.0."""
    with pytest.raises(ConfigError, match=where):
        as_float_array(value, "p")


def test_nested_lists_name_the_entry():
    with pytest.raises(ConfigError, match=r"^m\[1\]\[0\]: got 'a'"):
        as_float_array([[1.0, 2.0], ["a", 3.0]], "m", ndim=2)


def test_numeric_lists_accept_numbers_and_bound_magnitudes():
    np.testing.assert_array_equal(as_float_array([1, 2.5, np.float32(3)], "p"), [1.0, 2.5, 3.0])
    np.testing.assert_array_equal(as_float_array(np.arange(3), "p"), [0.0, 1.0, 2.0])
    with pytest.raises(ConfigError, match=r"^p: got .*magnitude <= 10 \(m\)"):
        as_float_array([1.0, -11.0], "p", max_abs=10, unit="m")


@pytest.mark.parametrize("value", ["", "   ", None, 5, ["temperate"]])
def test_as_str_rejects_empty_and_non_strings(value):
    with pytest.raises(ConfigError, match=r"^ocean: got "):
        as_str(value, "ocean")
    assert as_str("temperate", "ocean") == "temperate"
