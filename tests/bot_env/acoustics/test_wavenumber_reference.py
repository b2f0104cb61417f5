"""The wavenumber-integration reference against closed forms, then PyRAM against it.

The closed forms are written here, independently of the solver: the Lloyd mirror of an
isovelocity half-space (image source) and the normal-mode sum of a Pekeris waveguide (its
trapped modes found by bisection on the characteristic equation).
"""

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import hankel1

from bot_env.acoustics.pyram_solver import compute_field
from bot_env.acoustics.reference import (
    FluidHalfSpace,
    ReferenceSettings,
    range_smoothed_tl,
    reference_field,
    wavenumber_integration,
)
from bot_env.acoustics.settings import FieldGrid, SolverSettings
from bot_env.ocean import load_ocean
from bot_env.validation import ConfigError


def _not_in_null(tl: np.ndarray, tl_incoherent: np.ndarray, margin_db: float = 5.0) -> np.ndarray:
    """Points whose coherent loss is within ``margin_db`` of the incoherent sum."""
    return tl < tl_incoherent + margin_db


def test_lloyd_mirror_of_an_isovelocity_half_space():
    """Water over water (no reflection from the floor): the field is the source and its image."""
    f, c, depth, zs = 50.0, 1500.0, 300.0, 50.0
    k0 = 2 * np.pi * f / c
    r = np.arange(200.0, 3001.0, 10.0)  # beyond the evanescent near field of the source
    z = np.array([10.0, 25.0, 50.0, 100.0, 150.0, 250.0])
    ref = wavenumber_integration(
        np.array([0.0, depth]),
        np.array([c, c]),
        depth,
        FluidHalfSpace(c, 1.0, 0.0),
        f,
        zs,
        r,
        z,
    )
    r1 = np.hypot(r[None, :], z[:, None] - zs)
    r2 = np.hypot(r[None, :], z[:, None] + zs)
    exact = np.exp(1j * k0 * r1) / r1 - np.exp(1j * k0 * r2) / r2
    tl = -20 * np.log10(np.abs(exact))
    # the two paths interfere as 2 sin(k0 (r2 - r1) / 2): nulls where that factor is small
    ok = np.abs(np.sin(0.5 * k0 * (r2 - r1))) > 0.2
    assert ok.mean() > 0.5
    diff = np.abs(ref.tl - tl)
    assert diff[ok].max() < 0.5
    assert np.median(diff) < 0.1


def _pekeris_modes(f, c, cb, rhob, depth, zs, z, r):
    """Coherent and incoherent trapped-mode TL (dB) of a Pekeris waveguide, shape (Z, R)."""
    w = 2 * np.pi * f
    k0, kb = w / c, w / cb

    def characteristic(kz):
        gamma = np.sqrt(k0**2 - kz**2 - kb**2)
        return np.sin(kz * depth) * gamma + rhob * kz * np.cos(kz * depth)

    grid = np.linspace(1e-9, np.sqrt(k0**2 - kb**2) - 1e-12, 20001)
    v = characteristic(grid)
    roots = [
        brentq(characteristic, a, b)
        for a, b, va, vb in zip(grid[:-1], grid[1:], v[:-1], v[1:], strict=True)
        if va * vb < 0
    ]
    coherent = np.zeros((z.size, r.size), complex)
    incoherent = np.zeros((z.size, r.size))
    for kz in roots:
        k = np.sqrt(k0**2 - kz**2)
        gamma = np.sqrt(k**2 - kb**2)
        norm = (
            depth / 2
            - np.sin(2 * kz * depth) / (4 * kz)
            + np.sin(kz * depth) ** 2 / (2 * rhob * gamma)
        )
        term = 0.25j * np.sin(kz * zs) * np.sin(kz * z)[:, None] * hankel1(0, k * r)[None] / norm
        coherent += term
        incoherent += np.abs(term) ** 2
    tl = -20 * np.log10(4 * np.pi * np.abs(coherent))
    return tl, -10 * np.log10(16 * np.pi**2 * incoherent), len(roots)


def test_pekeris_waveguide_against_its_normal_mode_sum():
    """At 5-10 km the leaky modes have died out: the field is the trapped-mode sum."""
    f, c, cb, rhob, depth, zs = 50.0, 1500.0, 1800.0, 1.8, 100.0, 36.0
    r = np.arange(5000.0, 10001.0, 50.0)
    z = np.array([10.0, 30.0, 46.0, 70.0, 90.0])
    tl, tl_inc, n_modes = _pekeris_modes(f, c, cb, rhob, depth, zs, z, r)
    assert n_modes == 4
    ref = wavenumber_integration(
        np.array([0.0, depth]), np.array([c, c]), depth, FluidHalfSpace(cb, rhob), f, zs, r, z
    )
    diff = np.abs(ref.tl - tl)
    ok = _not_in_null(tl, tl_inc)
    assert ok.mean() > 0.3
    assert diff[ok].max() < 0.5
    assert diff.mean() < 0.15


def test_pekeris_attenuation_makes_the_field_weaker():
    """A lossy seabed only removes energy (a sign check of the complex sound speed)."""
    r = np.array([3000.0, 6000.0])
    z = np.array([30.0, 60.0])
    args = (np.array([0.0, 100.0]), np.array([1500.0, 1500.0]), 100.0)
    lossless = wavenumber_integration(*args, FluidHalfSpace(1800.0, 1.8, 0.0), 50.0, 36.0, r, z)
    lossy = wavenumber_integration(*args, FluidHalfSpace(1800.0, 1.8, 1.0), 50.0, 36.0, r, z)
    smooth_lossless = -10 * np.log10(np.mean(10 ** (-lossless.tl / 10)))
    smooth_lossy = -10 * np.log10(np.mean(10 ** (-lossy.tl / 10)))
    assert smooth_lossy > smooth_lossless + 1.0


def test_pyram_agrees_with_the_reference_in_the_temperate_ocean_at_short_range():
    """PyRAM's production settings against the reference, temperate ocean, 50 Hz, 1-5 km.

    Two independent solutions of the same ocean. At 50 Hz PyRAM's step is the grid's 50 m
    (1.7 wavelengths), whose propagator damps a wave at 60 deg by 0.2 dB and at 65 deg by
    1.6 dB per 10 km (``benchmarks/pe_reference.py --part propagator --ocean temperate
    --frequency 50 --variants default``), little over 1-5 km. Tolerances:
    mean 0.3 dB, four times the measured 0.08 dB and well above the reference's own error
    (0.05 dB); max 2 dB, measured 1.1 dB 10 m below the surface at 1.5 km, where the loss
    changes by several dB within one 10 m cell. A PE that lost the steep spectrum, as the
    default does in the Munk ocean, misses by several dB.
    """
    ocean = load_ocean("temperate")
    f, zs = 50.0, 100.0
    grid = FieldGrid(max_range=5500.0, range_step=50.0, max_depth=400.0, depth_step=10.0)
    pe = compute_field(ocean, f, zs, grid, SolverSettings())
    r = pe.ranges[1:]
    ref = reference_field(ocean, f, zs, r, pe.depths, depth_cell=10.0, cell_points=5)
    a = range_smoothed_tl(pe.values[:, 1:], r, 1000.0)
    b = range_smoothed_tl(ref, r, 1000.0)
    band = (r >= 1000.0) & (r <= 5000.0)
    diff = np.abs(a - b)[1:, band]  # below the surface row
    assert diff.mean() < 0.3
    assert diff.max() < 2.0


def test_range_smoothing_is_an_intensity_mean():
    tl = np.array([[10.0, 20.0, 30.0, 40.0]])
    out = range_smoothed_tl(tl, np.array([0.0, 1.0, 2.0, 3.0]), 2.0)
    expect = -10 * np.log10(np.mean(10 ** (-np.array([10.0, 20.0, 30.0]) / 10)))
    assert out[0, 1] == pytest.approx(expect)
    assert out[0, 0] == pytest.approx(-10 * np.log10(np.mean(10 ** (-np.array([10.0, 20.0]) / 10))))


def test_bad_inputs_name_the_field():
    args = (np.array([0.0, 100.0]), np.array([1500.0, 1500.0]), 100.0, FluidHalfSpace(1800, 1.8))
    with pytest.raises(ConfigError, match="source_depth"):
        wavenumber_integration(*args, 50.0, 100.0, np.array([1000.0]), np.array([10.0]))
    with pytest.raises(ConfigError, match="depths"):
        wavenumber_integration(*args, 50.0, 30.0, np.array([1000.0]), np.array([150.0]))
    with pytest.raises(ConfigError, match="ranges"):
        wavenumber_integration(*args, 50.0, 30.0, np.array([0.0]), np.array([10.0]))
    with pytest.raises(ConfigError, match="points_per_wavelength"):
        ReferenceSettings(points_per_wavelength=2.0)
    with pytest.raises(ConfigError, match=r"bottom\.density"):
        FluidHalfSpace(1800.0, -1.0)
