"""PyRAM fields: our driver of its marching loop against ``PyRAM.run()``, and settings."""

import numpy as np
import pytest
from helpers import small_ocean_spec

from bot_env.acoustics import pyram_solver
from bot_env.acoustics.pyram_solver import FieldComputationError, compute_field
from bot_env.acoustics.settings import FieldGrid, SolverSettings
from bot_env.ocean import Ocean


def test_point_sampled_mode_reproduces_pyram_run():
    """Our marching loop is PyRAM's: point-sampled output equals PyRAM.run() exactly."""
    from pyram.PyRAM import PyRAM

    ocean = Ocean.from_dict(small_ocean_spec(volume_absorption="none"))
    f, zs = 100.0, 120.0  # wavelength 15 m
    settings = SolverSettings(dr_wavelengths=5 / 3, dz_wavelengths=1 / 30, cell_average=False)
    grid = FieldGrid(max_range=2000.0, range_step=50.0, max_depth=600.0, depth_step=10.0)
    ours = compute_field(ocean, f, zs, grid, settings)

    dr, dz = 25.0, 0.5
    env = pyram_solver._pyram_inputs(ocean)
    ref = PyRAM(
        f,
        zs,
        zs,
        env["z_ss"],
        env["rp_ss"],
        env["cw"],
        env["z_sb"],
        env["rp_sb"],
        env["cb"],
        env["rhob"],
        env["attn"],
        env["rbzb"],
        np=8,
        ns=1,
        lyrw=20.0,
        dr=dr,
        dz=dz,
        rmax=2100.0,
        zmplt=600.0,
        ndr=1,
        ndz=1,
    ).run()
    vr, vz, tlg = ref["Ranges"], ref["Depths"], ref["TL Grid"]
    checked = 0
    for n, r in enumerate(ours.ranges):
        if r == 0:
            continue
        k = int(np.argmin(np.abs(vr - r)))
        assert vr[k] == pytest.approx(r)
        for m, z in enumerate(ours.depths):
            angle = np.degrees(np.arctan2(abs(z - zs), r))
            if z == 0 or angle > settings.near_field_cone_deg:
                continue
            i = int(np.argmin(np.abs(vz - z)))
            assert ours.values[m, n] == pytest.approx(tlg[i, k], abs=1e-6)
            checked += 1
    assert checked > 1000


def test_spherical_spreading_near_the_source():
    """Near a deep source with no bottom return, TL is the Lloyd-mirror (image) sum, ~20 log r."""
    spec = small_ocean_spec(
        water_depth=2000.0,
        sound_speed={"kind": "table", "depths": [0, 2000], "speeds": [1500, 1500]},
        # matched, very lossy seabed: no bottom reflection
        seabed={"sound_speed": 1500.0, "density": 1.0, "attenuation": 10.0},
        volume_absorption="none",
    )
    ocean = Ocean.from_dict(spec)
    zs = 1000.0
    grid = FieldGrid(max_range=2000.0, range_step=50.0, max_depth=2000.0, depth_step=10.0)
    fld = compute_field(ocean, 100.0, zs, grid)
    rr, zz = np.meshgrid(fld.ranges, fld.depths)
    sel = (rr >= 300) & (rr <= 2000) & (np.abs(zz - zs) <= 100)
    rr, zz = rr[sel], zz[sel]
    r1 = np.hypot(rr, zz - zs)  # direct path
    r2 = np.hypot(rr, zz + zs)  # surface image
    spherical = 20 * np.log10(r1)
    image_sum = -10 * np.log10(1 / r1**2 + 1 / r2**2)  # incoherent direct + surface image
    d_sph = fld.values[sel] - spherical
    d_img = fld.values[sel] - image_sum
    assert -4.0 < d_sph.mean() < 1.0, d_sph.mean()
    assert np.median(np.abs(d_img)) < 2.0, np.median(np.abs(d_img))
    # the loss grows like 20 log10 r: slope of a fit over the source-depth row
    row = fld.values[np.argmin(np.abs(fld.depths - zs)), (fld.ranges >= 300)]
    slope = np.polyfit(np.log10(fld.ranges[fld.ranges >= 300]), row, 1)[0]
    assert 15.0 < slope < 25.0, slope


def test_near_field_cone_is_spherical(small_ocean, small_grid):
    fld = compute_field(small_ocean, 100.0, 300.0, small_grid)
    # directly below the source at 100 m range: steeper than 65 deg
    z, r = 600.0, 100.0
    iz, ir = np.searchsorted(fld.depths, z), np.searchsorted(fld.ranges, r)
    expected = 20 * np.log10(np.hypot(r, z - 300.0)) + fld.absorption_db_per_m * r
    assert fld.values[iz, ir] == pytest.approx(expected)
    assert np.all(fld.values[:, 0] >= 0.0)


def test_field_is_plausible_and_described(small_ocean, small_grid):
    fld = compute_field(small_ocean, 100.0, 100.0, small_grid)
    assert fld.values.shape == (61, 61)
    assert np.isfinite(fld.values).all() and fld.values.min() >= 0.0
    assert 40.0 < np.median(fld.values) < 100.0
    meta = fld.metadata
    assert meta["ocean"] == "test-small" and meta["pyram_version"]
    assert meta["settings_used"] == SolverSettings().to_dict()


def test_caller_arrays_are_not_modified(small_ocean, small_grid):
    before = small_ocean.bathymetry.copy(), small_ocean.sound_speed.depths.copy()
    compute_field(small_ocean, 100.0, 100.0, small_grid)
    compute_field(small_ocean, 100.0, 100.0, small_grid)
    np.testing.assert_array_equal(small_ocean.bathymetry, before[0])
    np.testing.assert_array_equal(small_ocean.sound_speed.depths, before[1])


def test_implausible_output_is_rejected(small_ocean, small_grid, monkeypatch):
    def bad_run(ocean, frequency, zs, grid, settings):
        ranges = np.arange(3) * 50.0
        depths = np.arange(3) * 10.0
        return np.full((3, 3), -1000.0), ranges, depths

    monkeypatch.setattr(pyram_solver, "_run", bad_run)
    with pytest.raises(FieldComputationError, match=r"implausible.*-1000"):
        compute_field(small_ocean, 100.0, 100.0, small_grid)


def test_laguerre_failure_is_retried_with_a_warning(small_ocean, small_grid, monkeypatch):
    real_run = pyram_solver._run
    calls = []

    def flaky(ocean, frequency, zs, grid, settings):
        calls.append(settings.dr_wavelengths)
        if len(calls) == 1:
            raise ValueError("Laguerre method not converging. Try a different combination")
        return real_run(ocean, frequency, zs, grid, settings)

    monkeypatch.setattr(pyram_solver, "_run", flaky)
    with pytest.warns(RuntimeWarning, match="Laguerre.*retrying"):
        fld = compute_field(small_ocean, 100.0, 100.0, small_grid)
    assert calls[1] == pytest.approx(0.9 * calls[0])
    assert fld.metadata["settings_used"]["dr_wavelengths"] == pytest.approx(calls[1])


def test_solver_steps_follow_the_grid_at_low_frequency(small_grid):
    from bot_env.acoustics.pyram_solver import solver_steps

    # 300 Hz: lambda = 5 m, steps from the wavelength
    assert solver_steps(300.0, small_grid, SolverSettings()) == pytest.approx((15.0, 0.125))
    # 20 Hz: lambda = 75 m; 3 lambda would exceed the 50 m cells, so the grid sets dr
    assert solver_steps(20.0, small_grid, SolverSettings()) == pytest.approx((50.0, 1.875))
    point = SolverSettings(dr_wavelengths=8.0, cell_average=False)
    assert solver_steps(20.0, small_grid, point)[0] == pytest.approx(600.0)
