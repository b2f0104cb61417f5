"""TL fields: the bilinear lookup, its out-of-grid rule, validation and files."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bot_env.acoustics.field import FieldLookupError, TLField


def make_field(seed=0, nz=7, nr=9, dz=5.0, dr=50.0, alpha=1e-5):
    rng = np.random.default_rng(seed)
    return TLField(
        ranges=np.arange(nr) * dr,
        depths=np.arange(nz) * dz,
        values=rng.uniform(40, 120, size=(nz, nr)),
        source_depth=10.0,
        frequency=300.0,
        absorption_db_per_m=alpha,
    )


def test_lookup_equals_grid_on_grid_points():
    f = make_field()
    rr, zz = np.meshgrid(f.ranges, f.depths)
    np.testing.assert_allclose(f.tl(rr, zz), f.values, rtol=0, atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(st.floats(0, 400), st.floats(0, 30))
def test_lookup_is_bilinear_between_grid_points(r, z):
    f = make_field()
    # independent bilinear interpolation, written here from its definition
    i = min(int(r // 50.0), f.ranges.size - 2)
    k = min(int(z // 5.0), f.depths.size - 2)
    a, b = (r - f.ranges[i]) / 50.0, (z - f.depths[k]) / 5.0
    v = f.values
    expected = (
        (1 - a) * (1 - b) * v[k, i]
        + a * (1 - b) * v[k, i + 1]
        + (1 - a) * b * v[k + 1, i]
        + a * b * v[k + 1, i + 1]
    )
    assert float(f.tl(r, z)) == pytest.approx(expected, abs=1e-9)


def test_lookup_shapes_and_broadcasting():
    f = make_field()
    out = f.tl(np.full((3, 4), 120.0), 7.0)
    assert out.shape == (3, 4)
    assert f.tl(100.0, np.zeros(5)).shape == (5,)


def test_outside_the_grid():
    f = make_field()
    # depth clamped to the grid's water column
    assert float(f.tl(100.0, -20.0)) == pytest.approx(float(f.tl(100.0, 0.0)))
    assert float(f.tl(100.0, 1e4)) == pytest.approx(float(f.tl(100.0, f.max_depth)))
    # beyond max range: edge value plus cylindrical spreading and absorption
    r = 2 * f.max_range
    edge = float(f.tl(f.max_range, 12.0))
    expected = edge + 10 * np.log10(2.0) + f.absorption_db_per_m * f.max_range
    assert float(f.tl(r, 12.0)) == pytest.approx(expected)
    assert float(f.tl(3 * f.max_range, 12.0)) > float(f.tl(r, 12.0))
    # negative range is a distance
    assert float(f.tl(-100.0, 12.0)) == pytest.approx(float(f.tl(100.0, 12.0)))


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_queries_raise_a_clear_error(bad):
    f = make_field()
    with pytest.raises(FieldLookupError, match="finite"):
        f.tl(np.array([100.0, bad]), 10.0)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_field_with_non_finite_losses_is_refused(bad):
    """The kernels read a depth on a field row from that row alone, exact for finite fields."""
    f = make_field()
    values = f.values.copy()
    values[3, 4] = bad
    with pytest.raises(ValueError, match=r"TLField\.values: got 1 non-finite losses"):
        TLField(f.ranges, f.depths, values, f.source_depth, f.frequency)


def test_save_load_roundtrip(tmp_path):
    f = make_field()
    f.metadata["ocean"] = "x"
    f.save(tmp_path / "f.npz")
    g = TLField.load(tmp_path / "f.npz")
    np.testing.assert_array_equal(g.values, f.values)
    assert g.metadata == {"ocean": "x"}
    assert g.frequency == f.frequency and g.source_depth == f.source_depth


def test_shape_mismatch_is_rejected():
    with pytest.raises(ValueError, match="shape"):
        TLField(np.arange(3.0), np.arange(4.0), np.zeros((3, 4)), 1.0, 100.0)
