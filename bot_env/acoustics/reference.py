"""A wavenumber-integration (fast-field) reference for range-independent oceans.

An independent full-wave solution to measure the PyRAM fields against, in the way of SCOOTER
(Porter) and the fast-field programs of Jensen, Kuperman, Porter & Schmidt, *Computational
Ocean Acoustics* (2nd ed., 2011), ch. 4.

Method
------
Time dependence ``exp(-i omega t)``. The pressure of a point source of unit strength in a
horizontally stratified fluid is the Hankel transform of a depth-separated Green's function,

    p(r, z) = integral_0^inf g(k, z) J0(k r) k dk,
    rho d/dz(1/rho dg/dz) + (omega^2 / c(z)^2 - k^2) g = -delta(z - zs) / (2 pi),

normalised so that the free field is ``exp(i k0 R) / (4 pi R)``; the returned ``pressure`` is
``4 pi p``, so that ``TL = -20 log10 |pressure|`` is the loss re 1 m, PyRAM's convention.

* **Depth solver.** For every horizontal wavenumber, the Green's equation is solved on a mesh
  that has a node at the surface, the source, every receiver depth and the sea floor, with
  linear finite elements whose mass matrix is the average of the consistent and the lumped
  ones: on a uniform stretch this is Numerov's scheme, fourth order in the mesh step ``h``
  (relative error of the vertical wavenumber about ``(kz h)^4 / 480``; 15 points per
  wavelength give ~1e-4). The water density is 1 (PyRAM's assumption) and ``c(z)`` is
  interpolated linearly between the profile's samples (as PyRAM does). Boundaries: a
  pressure-release surface ``g(0) = 0``; at the floor ``z = D`` the seabed is a homogeneous
  fluid half-space (speed ``cb``, density ``rhob``, attenuation in dB per wavelength as a
  complex wavenumber ``kb = omega / cb (1 + i a / (40 pi log10 e))``) entered as the exact
  radiation (impedance) condition ``dg/dz = i sqrt(kb^2 - k^2) / rhob g`` with
  ``Im sqrt >= 0``: leaky (bottom-bouncing) energy is kept. Each wavenumber's tridiagonal
  system is solved by Gaussian elimination without pivoting (as SCOOTER does), in a numba loop
  over wavenumbers (memory ``O(nodes)``).
* **Wavenumber integration.** ``k = kappa - i eps`` on a midpoint grid
  ``kappa_n = (n + 1/2) dk``, ``dk = 2 pi / L``, ``L = range_period_factor * max range``,
  up to ``k_max = k_max_factor * omega / c_min`` with a cosine taper over the last
  ``taper_fraction`` of it. The offset ``eps = 3 / (L log10 e)`` (Jensen et al. 2011,
  ch. 4: the range-aliased images at ``r + L`` come in damped by 60 dB) moves the
  integration off the real-axis poles of the trapped modes. The kernel is the exact Bessel
  function of the complex argument, ``J0((kappa - i eps) r)``, which carries ``exp(eps r)``
  and so undoes the offset; no far-field approximation is made. The contour starts at
  ``k = 0`` with a short leg down to ``-i eps`` (Gauss-Legendre, ``N_LEG_POINTS``): left out,
  it leaves an error of about ``g(0) eps I1(eps r) / r``, which grows with range.

Assumptions: range-independent water column over a flat floor, one fluid half-space below (no
shear, no layers), no volume absorption (add it outside: :func:`reference_field` adds the
ocean's, as the PyRAM pipeline does). Units: metres, m/s, g/cm^3, Hz, dB.

Cost: ``n_k * n_nodes`` for the depth solves (``n_k ~ k_max_factor * omega / c_min * L / 2 pi``,
``n_nodes ~ points_per_wavelength * D / lambda``) and ``n_ranges * n_k * n_depths`` for the
transform; e.g. the Munk ocean at 300 Hz to 20 km with the defaults is 24 000 wavenumbers x
15 000 nodes, about 60 CPU s (``benchmarks/pe_reference.py``).
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numba import njit

from bot_env.ocean.ocean import absorption_db_per_m
from bot_env.validation import as_float, as_int, fail

if TYPE_CHECKING:
    from bot_env.ocean import Ocean

#: dB per wavelength to the imaginary part of the wavenumber: 1 / (40 pi log10 e)
DB_PER_WAVELENGTH_TO_ETA = 1.0 / (40.0 * math.pi * math.log10(math.e))
MAX_NODES = 400_000  # refuse meshes beyond this (memory and time)
N_LEG_POINTS = 8  # Gauss-Legendre points on the contour's leg from k = 0 to k = -i eps

__all__ = [
    "FluidHalfSpace",
    "ReferenceField",
    "ReferenceSettings",
    "range_smoothed_tl",
    "reference_field",
    "wavenumber_integration",
]


@dataclass(frozen=True)
class FluidHalfSpace:
    """The homogeneous fluid below the sea floor.

    Attributes
    ----------
    sound_speed : float
        Compressional speed (m/s).
    density : float
        Density (g/cm^3; water is 1).
    attenuation : float
        Compressional attenuation (dB per wavelength).
    """

    sound_speed: float
    density: float
    attenuation: float = 0.0

    def __post_init__(self) -> None:
        as_float(self.sound_speed, "bottom.sound_speed", gt=0, unit="m/s")
        as_float(self.density, "bottom.density", gt=0, unit="g/cm^3")
        as_float(self.attenuation, "bottom.attenuation", ge=0, unit="dB/wavelength")


@dataclass(frozen=True)
class ReferenceSettings:
    """Discretisation of the reference solver.

    Attributes
    ----------
    points_per_wavelength : float
        Target depth-mesh resolution at the slowest water speed (mesh step
        ``<= lambda_min / points_per_wavelength``).
    range_period_factor : float
        The wavenumber step is ``2 pi / (factor * max range)``; ``>= 1.5`` keeps the damped
        range-aliased images beyond the last range.
    k_max_factor : float
        Largest horizontal wavenumber, in units of ``omega / c_min`` (must exceed 1: the
        spectrum beyond the slowest water wavenumber is evanescent).
    taper_fraction : float
        Fraction of ``[0, k_max]`` at its upper end over which the integrand is tapered to 0
        (a cosine window), so that the truncation makes no spurious wave.
    """

    points_per_wavelength: float = 15.0
    range_period_factor: float = 4.0
    k_max_factor: float = 1.5
    taper_fraction: float = 0.15

    def __post_init__(self) -> None:
        as_float(self.points_per_wavelength, "reference.points_per_wavelength", ge=4, le=200)
        as_float(self.range_period_factor, "reference.range_period_factor", ge=1.5, le=20)
        as_float(self.k_max_factor, "reference.k_max_factor", gt=1.0, le=5.0)
        as_float(self.taper_fraction, "reference.taper_fraction", ge=0.0, lt=0.9)


@dataclass(frozen=True, eq=False)
class ReferenceField:
    """The reference pressure on a (depth, range) grid.

    Attributes
    ----------
    ranges : np.ndarray, shape (R,)
        Horizontal ranges (m), > 0.
    depths : np.ndarray, shape (Z,)
        Receiver depths (m), in ``[0, water depth]``.
    pressure : np.ndarray, shape (Z, R), complex
        ``4 pi p``: the pressure normalised by the free field at 1 m (no volume absorption).
    metadata : dict
        Mesh and wavenumber-grid sizes, ``eps`` (1/m), wall time (s).
    """

    ranges: np.ndarray
    depths: np.ndarray
    pressure: np.ndarray
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def tl(self) -> np.ndarray:
        """Transmission loss (dB re 1 m), shape (Z, R); ``inf`` where the pressure is 0."""
        with np.errstate(divide="ignore"):
            return -20.0 * np.log10(np.abs(self.pressure))


def _mesh(breakpoints: np.ndarray, h_target: float) -> np.ndarray:
    """Nodes (m) through every breakpoint, each interval cut in equal steps ``<= h_target``."""
    pieces = [breakpoints[:1]]
    for a, b in itertools.pairwise(breakpoints):
        n = max(1, math.ceil((b - a) / h_target - 1e-9))
        pieces.append(np.linspace(a, b, n + 1)[1:])
    return np.concatenate(pieces)


@njit(cache=True)
def _green(h, kw2, k2, bnd, src_node, out_slot, n_out):
    """g(k, z) at the output nodes, for every k: shape (n_k, n_out).

    h: (N,) element lengths (m); kw2: (N+1,) (omega/c)^2 at the nodes; k2: (n_k,) k^2;
    bnd: (n_k,) i kz_b / rho_b; src_node in 1..N; out_slot: (N+1,) -1 or output column.
    Unknowns are the nodes 1..N (g = 0 at node 0); every row is scaled by the element lengths.
    Thomas elimination (no pivoting), one wavenumber at a time.
    """
    n = h.size
    n_k = k2.size
    out = np.zeros((n_k, n_out), dtype=np.complex128)
    cp = np.empty(n, dtype=np.complex128)
    dp = np.empty(n, dtype=np.complex128)
    src_rhs = -1.0 / (2.0 * np.pi)
    for ik in range(n_k):
        kk = k2[ik]
        prev_cp = 0.0 + 0.0j
        prev_dp = 0.0 + 0.0j
        for i in range(n):
            j = i + 1  # node
            hl = h[j - 1]
            diag = -1.0 / hl + (5.0 / 12.0) * hl * (kw2[j] - kk)
            sub = 1.0 / hl + (hl / 12.0) * (kw2[j - 1] - kk)
            if j < n:
                hr = h[j]
                diag += -1.0 / hr + (5.0 / 12.0) * hr * (kw2[j] - kk)
                sup = 1.0 / hr + (hr / 12.0) * (kw2[j + 1] - kk)
            else:
                diag += bnd[ik]
                sup = 0.0 + 0.0j
            rhs = src_rhs if j == src_node else 0.0
            if i == 0:
                sub = 0.0 + 0.0j  # g(0) = 0
            m = diag - sub * prev_cp
            prev_cp = sup / m
            prev_dp = (rhs - sub * prev_dp) / m
            cp[i] = prev_cp
            dp[i] = prev_dp
        x = dp[n - 1]
        if out_slot[n] >= 0:
            out[ik, out_slot[n]] = x
        for i in range(n - 2, -1, -1):
            x = dp[i] - cp[i] * x
            slot = out_slot[i + 1]
            if slot >= 0:
                out[ik, slot] = x
    return out


def wavenumber_integration(
    ssp_depths: np.ndarray,
    ssp_speeds: np.ndarray,
    water_depth: float,
    bottom: FluidHalfSpace,
    frequency: float,
    source_depth: float,
    ranges: np.ndarray,
    depths: np.ndarray,
    settings: ReferenceSettings | None = None,
) -> ReferenceField:
    """The full-wave pressure field of a point source over a fluid half-space.

    Parameters
    ----------
    ssp_depths, ssp_speeds : np.ndarray, shape (K,)
        Sound speed profile (m, m/s), increasing depths from 0 to at least ``water_depth``;
        linear in between.
    water_depth : float
        Depth of the flat sea floor (m).
    bottom : FluidHalfSpace
        The seabed half-space.
    frequency : float
        Hz.
    source_depth : float
        Source depth (m), strictly inside the water.
    ranges : np.ndarray, shape (R,)
        Horizontal ranges (m), > 0.
    depths : np.ndarray, shape (Z,)
        Receiver depths (m), in ``[0, water_depth]``.
    settings : ReferenceSettings, optional
        Discretisation (default ``ReferenceSettings()``).

    Returns
    -------
    ReferenceField
        ``pressure`` of shape (Z, R), normalised by the free field at 1 m.

    Raises
    ------
    ConfigError
        For an input out of range (naming it) or a mesh of more than ``MAX_NODES`` nodes.
    """
    settings = settings or ReferenceSettings()
    t0 = time.perf_counter()
    f, depth, zs, ranges, depths, z_ssp, c_ssp = _check_inputs(
        ssp_depths, ssp_speeds, water_depth, frequency, source_depth, ranges, depths
    )
    omega = 2.0 * math.pi * f
    c_min = float(np.interp(np.linspace(0.0, depth, 2001), z_ssp, c_ssp).min())
    c_min = min(c_min, float(c_ssp[(z_ssp >= 0) & (z_ssp <= depth)].min()))
    h_target = c_min / f / settings.points_per_wavelength
    mesh = _depth_mesh(z_ssp, c_ssp, omega, depth, zs, depths, h_target)
    wn = _wavenumbers(ranges, omega, c_min, settings)
    bnd = _bottom_impedance(bottom, omega, wn.k)

    t1 = time.perf_counter()
    n_out = mesh.unique_depths.size
    g = _green(
        mesh.h, mesh.kw2.astype(np.complex128), wn.k**2, bnd, mesh.src_node, mesh.out_slot, n_out
    )
    t2 = time.perf_counter()

    pressure = _hankel_transform(ranges, wn.k, wn.weights[:, None] * g, wn.n_k)  # (Zu, R)
    meta = {
        "n_nodes": int(mesh.nodes.size),
        "mesh_step_max_m": float(mesh.h.max()),
        "n_k": int(wn.n_k),
        "dk_per_m": wn.dk,
        "eps_per_m": wn.eps,
        "k_max_per_m": wn.k_max,
        "depth_solve_s": t2 - t1,
        "wall_time_s": time.perf_counter() - t0,
    }
    return ReferenceField(
        ranges=ranges, depths=depths, pressure=pressure[mesh.inverse], metadata=meta
    )


def _check_inputs(
    ssp_depths: np.ndarray,
    ssp_speeds: np.ndarray,
    water_depth: float,
    frequency: float,
    source_depth: float,
    ranges: np.ndarray,
    depths: np.ndarray,
) -> tuple[float, float, float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`wavenumber_integration`'s inputs checked (``ConfigError``), as floats and arrays."""
    f = as_float(frequency, "frequency", gt=0, le=20_000, unit="Hz")
    depth = as_float(water_depth, "water_depth", gt=0, unit="m")
    zs = as_float(source_depth, "source_depth", gt=0, lt=depth, unit="m")
    ranges = np.asarray(ranges, dtype=float).ravel()
    depths = np.asarray(depths, dtype=float).ravel()
    if ranges.size == 0 or not np.all(np.isfinite(ranges)) or ranges.min() <= 0:
        raise fail("ranges", ranges, "a non-empty array of finite ranges > 0 m")
    if depths.size == 0 or not np.all(np.isfinite(depths)):
        raise fail("depths", depths, "a non-empty array of finite depths")
    if depths.min() < 0 or depths.max() > depth:
        raise fail("depths", (depths.min(), depths.max()), f"within [0, {depth:g}] m")
    z_ssp = np.asarray(ssp_depths, dtype=float)
    c_ssp = np.asarray(ssp_speeds, dtype=float)
    if z_ssp.shape != c_ssp.shape or z_ssp.ndim != 1 or z_ssp[-1] < depth or z_ssp[0] > 0:
        raise fail("ssp_depths", (z_ssp.min(), z_ssp.max()), f"a profile covering [0, {depth:g}] m")
    return f, depth, zs, ranges, depths, z_ssp, c_ssp


@dataclass(frozen=True, eq=False)
class _DepthMesh:
    """The depth solver's mesh and where the source and the receivers are on it."""

    nodes: np.ndarray  # (n,) m: surface, source, every receiver depth and the floor are nodes
    h: np.ndarray  # (n - 1,) m: the mesh steps
    kw2: np.ndarray  # (n,) (omega / c)^2 at the nodes
    src_node: int
    unique_depths: np.ndarray  # (Zu,) the distinct receiver depths, increasing
    inverse: np.ndarray  # (Z,) index of each receiver depth in unique_depths
    out_slot: np.ndarray  # (n,) the column of each node in the output (-1: not a receiver)


def _depth_mesh(
    z_ssp: np.ndarray,
    c_ssp: np.ndarray,
    omega: float,
    depth: float,
    zs: float,
    depths: np.ndarray,
    h_target: float,
) -> _DepthMesh:
    """The mesh of steps at most ``h_target`` (m) with a node at every depth that matters."""
    breaks = np.unique(np.concatenate([[0.0, zs, depth], depths]))
    nodes = _mesh(breaks, h_target)
    if nodes.size > MAX_NODES:
        raise fail("depth mesh", nodes.size, f"<= {MAX_NODES} nodes (lower the frequency or depth)")
    h = np.diff(nodes)
    kw2 = (omega / np.interp(nodes, z_ssp, c_ssp)) ** 2
    node_of = {float(z): i for i, z in enumerate(nodes)}
    src_node = node_of[zs]
    unique_depths, inverse = np.unique(depths, return_inverse=True)
    out_slot = np.full(nodes.size, -1, dtype=np.int64)
    for col, z in enumerate(unique_depths):
        out_slot[node_of[float(z)]] = col
    return _DepthMesh(nodes, h, kw2, src_node, unique_depths, inverse, out_slot)


@dataclass(frozen=True, eq=False)
class _Wavenumbers:
    """The integration contour: the leg from k = 0 to -i eps, then the tapered midpoints."""

    k: np.ndarray  # (N_LEG_POINTS + n_k,) complex wavenumbers (1/m)
    weights: np.ndarray  # (N_LEG_POINTS + n_k,) quadrature weights times k
    n_k: int  # midpoints on the shifted real axis
    dk: float  # 1/m
    eps: float  # 1/m, the contour's offset below the real axis
    k_max: float  # 1/m


def _wavenumbers(
    ranges: np.ndarray, omega: float, c_min: float, settings: ReferenceSettings
) -> _Wavenumbers:
    """The contour: the leg from 0 to -i eps, then midpoints below the real axis, tapered."""
    period = settings.range_period_factor * float(ranges.max())
    dk = 2.0 * math.pi / period
    eps = 3.0 / (period * math.log10(math.e))
    k_max = settings.k_max_factor * omega / c_min
    n_k = math.ceil(k_max / dk)
    kappa = (np.arange(n_k) + 0.5) * dk
    k = kappa - 1j * eps
    taper = np.ones(n_k)
    if settings.taper_fraction > 0:
        k_taper = (1.0 - settings.taper_fraction) * k_max
        ramp = kappa > k_taper
        taper[ramp] = np.cos(0.5 * math.pi * (kappa[ramp] - k_taper) / (k_max - k_taper)) ** 2

    t_gl, w_gl = np.polynomial.legendre.leggauss(N_LEG_POINTS)
    k_leg = -0.5j * eps * (t_gl + 1.0)
    k = np.concatenate([k_leg, k])
    k_weights = np.concatenate([k_leg * (-0.5j * eps * w_gl), k[N_LEG_POINTS:] * dk * taper])
    return _Wavenumbers(k, k_weights, n_k, dk, eps, k_max)


def _bottom_impedance(bottom: FluidHalfSpace, omega: float, k: np.ndarray) -> np.ndarray:
    """The floor's radiation condition per wavenumber: ``i kz_b / rho_b`` (Im kz_b >= 0)."""
    kb = omega / bottom.sound_speed * (1.0 + 1j * DB_PER_WAVELENGTH_TO_ETA * bottom.attenuation)
    kzb = np.sqrt(kb**2 - k**2)
    kzb = np.where(kzb.imag < 0, -kzb, kzb)  # the radiating / decaying branch
    return 1j * kzb / bottom.density


def _hankel_transform(
    ranges: np.ndarray, k: np.ndarray, weights: np.ndarray, n_k: int
) -> np.ndarray:
    """``4 pi sum_k J0(k r) weights[k]`` at every range: the pressure (Zu, R), complex.

    ``weights`` (n_k + legs, Zu): the Green's function times the quadrature weights.
    """
    from scipy.special import jv

    pressure = np.empty((weights.shape[1], ranges.size), dtype=np.complex128)
    chunk = max(1, 2_000_000 // n_k)
    for start in range(0, ranges.size, chunk):
        rr = ranges[start : start + chunk]
        bessel = jv(0, np.outer(rr, k))  # (chunk, n_k), carries exp(eps r)
        pressure[:, start : start + chunk] = (bessel @ weights).T
    pressure *= 4.0 * math.pi
    return pressure


def reference_field(
    ocean: Ocean,
    frequency: float,
    source_depth: float,
    ranges: np.ndarray,
    depths: np.ndarray,
    settings: ReferenceSettings | None = None,
    *,
    depth_cell: float = 0.0,
    cell_points: int = 5,
) -> np.ndarray:
    """Reference transmission loss (dB) of a range-independent bot_env ocean.

    The ocean's profile, flat floor and seabed half-space, plus its volume absorption
    ``alpha r`` (as :func:`bot_env.acoustics.pyram_solver.compute_field` adds it).

    Parameters
    ----------
    ocean : Ocean
        A range-independent ocean (flat floor).
    frequency, source_depth : float
        Hz, m.
    ranges : np.ndarray, shape (R,)
        Ranges (m), > 0.
    depths : np.ndarray, shape (Z,)
        Receiver depths (m), within the water.
    settings : ReferenceSettings, optional
        Discretisation.
    depth_cell : float
        If > 0, the intensity is averaged over ``cell_points`` depths evenly spread across
        ``[z - depth_cell/2, z + depth_cell/2]`` (clipped to the water), as the PyRAM fields
        average over their output cells (m).
    cell_points : int
        Number of depths per cell (>= 1).

    Returns
    -------
    np.ndarray, shape (Z, R)
        TL in dB re 1 m (``inf`` at a pressure-release surface point).

    Raises
    ------
    ConfigError
        For a sloping floor or an input out of range.
    """
    if not ocean.is_range_independent:
        raise fail("ocean", ocean.name, "a range-independent ocean (flat floor)")
    as_float(depth_cell, "depth_cell", ge=0, unit="m")
    n_sub = as_int(cell_points, "cell_points", ge=1, le=50)
    depth = float(ocean.water_depth(0.0))
    depths = np.asarray(depths, dtype=float).ravel()
    sub = _cell_depths(depths, depth_cell, n_sub, depth)
    seabed = ocean.seabed
    ref = wavenumber_integration(
        ocean.sound_speed.depths,
        ocean.sound_speed.speeds,
        depth,
        FluidHalfSpace(seabed.sound_speed, seabed.density, seabed.attenuation),
        frequency,
        source_depth,
        ranges,
        np.round(sub.ravel(), 9),
        settings,
    )
    intensity = (np.abs(ref.pressure) ** 2).reshape(depths.size, sub.shape[1], -1).mean(axis=1)
    alpha = absorption_db_per_m(ocean.volume_absorption, float(frequency))
    with np.errstate(divide="ignore"):
        return -10.0 * np.log10(intensity) + alpha * np.asarray(ranges, dtype=float)[None, :]


def _cell_depths(depths: np.ndarray, depth_cell: float, n_sub: int, depth: float) -> np.ndarray:
    """The depths (Z, n_sub) averaged over for each receiver depth (Z, 1 without a cell)."""
    if depth_cell > 0 and n_sub > 1:
        offsets = (np.arange(n_sub) + 0.5) / n_sub - 0.5
        return np.clip(depths[:, None] + depth_cell * offsets[None, :], 0.0, depth)
    return depths[:, None]


def range_smoothed_tl(tl: np.ndarray, ranges: np.ndarray, window: float) -> np.ndarray:
    """TL (dB) smoothed in range: the intensity averaged over a centred window.

    Parameters
    ----------
    tl : np.ndarray, shape (Z, R)
        Loss in dB on a regular range grid.
    ranges : np.ndarray, shape (R,)
        Regular ranges (m).
    window : float
        Full width of the running mean (m); at the ends the window is cut to the grid.

    Returns
    -------
    np.ndarray, shape (Z, R)
        ``-10 log10(mean of 10^(-TL/10) over the window)``.
    """
    ranges = np.asarray(ranges, dtype=float)
    step = float(ranges[1] - ranges[0]) if ranges.size > 1 else 1.0
    half = max(0, round(0.5 * as_float(window, "window", ge=0, unit="m") / step))
    intensity = 10.0 ** (-np.asarray(tl, dtype=float) / 10.0)
    csum = np.concatenate([np.zeros((intensity.shape[0], 1)), np.cumsum(intensity, axis=1)], 1)
    idx = np.arange(ranges.size)
    lo = np.clip(idx - half, 0, ranges.size)
    hi = np.clip(idx + half + 1, 0, ranges.size)
    mean = (csum[:, hi] - csum[:, lo]) / (hi - lo)[None, :]
    with np.errstate(divide="ignore"):
        return -10.0 * np.log10(mean)
