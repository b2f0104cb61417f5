"""Tests of the Gaussian-law quantizer (:mod:`agents.planning.gaussian_grids`, method "gaussian").

The references are computed here without the module's code: closed forms (``M = 1, 2``), a
symmetric 3-point Lloyd-Max fixed point solved with :func:`scipy.optimize.brentq`, centroids by
numerical quadrature, brute-force Monte Carlo, and a converged Lloyd quantizer built on
:func:`scipy.cluster.vq.vq`.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import reference_lloyd
from scipy import integrate, optimize, stats
from scipy.cluster.vq import vq

from agents.planning import gaussian_grids as gg
from agents.planning.gaussian_grids import (
    GridCacheWarning,
    LearnEffort,
    gaussian_centers,
    learn_gaussian_grid,
    standard_normal_grid,
)
from agents.planning.normal_1d import normal_distortion_1d, normal_quantizer_1d
from agents.planning.quantization import quantize_chain, time_to_go_scales
from agents.planning.quantizer_config import QuantizerConfig
from agents.planning.vq_kernels import clvq_pass, lloyd_step
from bot_env.models.targets import NCVTargetModel
from bot_env.validation import ConfigError

DT = 60.0  # s
SIGMA = 0.005  # m/s^2


def mc_distortion(points: np.ndarray, test: np.ndarray) -> float:
    """Mean squared distance of ``test`` (n, d) to the nearest of ``points`` (M, d) (scipy)."""
    return float(np.mean(vq(test, points, check_finite=False)[1] ** 2))


# ---------------------------------------------------------------------------------------------
# exact 1-D
# ---------------------------------------------------------------------------------------------


def test_exact_1d_closed_forms():
    one = normal_quantizer_1d(1)
    np.testing.assert_array_equal(one.points, [0.0])
    assert one.distortion == 1.0
    two = normal_quantizer_1d(2)
    np.testing.assert_allclose(two.points, [-math.sqrt(2 / math.pi), math.sqrt(2 / math.pi)])
    assert two.distortion == pytest.approx(1 - 2 / math.pi, abs=1e-14)
    np.testing.assert_allclose(two.weights, [0.5, 0.5], atol=1e-15)


def test_exact_1d_three_points_against_an_independent_fixed_point():
    # {-a, 0, a}: a is the centroid of [a/2, inf): a = phi(a/2) / (1 - Phi(a/2))
    a = optimize.brentq(
        lambda v: v - stats.norm.pdf(v / 2) / stats.norm.sf(v / 2), 0.5, 3.0, xtol=1e-15
    )
    distortion = 1.0 - 2.0 * a * a * stats.norm.sf(a / 2)  # E X^2 - E q(X)^2 at a fixed point
    three = normal_quantizer_1d(3)
    np.testing.assert_allclose(three.points, [-a, 0.0, a], atol=1e-13)
    assert three.distortion == pytest.approx(distortion, abs=1e-13)
    # the classical values of Max (1960): 0.1902 for M = 3, 0.1175 for M = 4
    assert three.distortion == pytest.approx(0.1902, abs=1e-4)
    assert normal_quantizer_1d(4).distortion == pytest.approx(0.1175, abs=1e-4)


@pytest.mark.parametrize("m", [5, 12])
def test_exact_1d_points_are_centroids_by_quadrature(m):
    q = normal_quantizer_1d(m)
    assert np.all(np.diff(q.points) > 0)
    np.testing.assert_allclose(q.points, -q.points[::-1], atol=0)
    edges = np.concatenate([[-np.inf], 0.5 * (q.points[1:] + q.points[:-1]), [np.inf]])
    for i in range(m):
        mass = integrate.quad(stats.norm.pdf, edges[i], edges[i + 1], epsabs=1e-14)[0]
        first = integrate.quad(
            lambda v: v * stats.norm.pdf(v), edges[i], edges[i + 1], epsabs=1e-14
        )[0]
        assert q.points[i] == pytest.approx(first / mass, abs=1e-9)
        assert q.weights[i] == pytest.approx(mass, abs=1e-12)
    assert q.residual < 1e-12


def test_exact_1d_distortion_formula_and_large_m():
    rng = np.random.default_rng(0)
    grid = np.sort(rng.normal(0.0, 1.5, 9))  # any grid, not optimal
    test = rng.standard_normal((400_000, 1))
    assert normal_distortion_1d(grid) == pytest.approx(mc_distortion(grid[:, None], test), rel=0.01)
    big = normal_quantizer_1d(2000)
    assert big.residual < 1e-11
    # Panter-Dite: M^2 D -> sqrt(3) pi / 2 = 2.7207 (from below for the normal law)
    assert 2.70 < big.distortion * 2000**2 < math.sqrt(3) * math.pi / 2
    # optimal: a perturbation of the points only raises the (exact) distortion
    for seed in range(3):
        noise = np.random.default_rng(seed).normal(0, 1e-3, 2000)
        assert normal_distortion_1d(big.points + noise) > big.distortion


def test_learnt_1d_grid_approaches_the_exact_one():
    effort = LearnEffort(clvq_samples=400_000, lloyd_iters=30, lloyd_samples=100_000)
    grid = learn_gaussian_grid(np.ones(1), 10, effort, np.random.default_rng(1))
    exact = normal_quantizer_1d(10).distortion
    assert normal_distortion_1d(grid[:, 0]) < 1.005 * exact


# ---------------------------------------------------------------------------------------------
# method="gaussian" on N(0, I_d), out of sample
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("m", [50, 100, 500])
def test_gaussian_method_is_within_one_percent_of_the_exact_optimum_in_1d(m):
    samples = np.random.default_rng(m).standard_normal((20_000, 1, 1))
    exact = normal_quantizer_1d(m)
    test = np.random.default_rng(10_000 + m).standard_normal((500_000, 1))
    ratios = {}
    for method in ("gaussian", "clvq"):
        chain = quantize_chain(samples, QuantizerConfig(n_points=m, method=method), seed=3)
        # out of sample: on fresh points (paired with the exact grid), and in closed form
        ratios[method] = mc_distortion(chain.grids[0], test) / mc_distortion(
            exact.points[:, None], test
        )
        if method == "gaussian":
            assert normal_distortion_1d(chain.grids[0][:, 0]) < 1.01 * exact.distortion
    assert ratios["gaussian"] < 1.01, ratios
    assert ratios["clvq"] > 1.05, ratios  # the default is far from it (x1.8 at M = 50)


def test_gaussian_method_in_2d_matches_a_strong_reference():
    m = 30
    rng = np.random.default_rng(21)
    test = rng.standard_normal((300_000, 2))
    big = rng.standard_normal((150_000, 2))
    reference = min(
        mc_distortion(reference_lloyd(big, m, seed, rel_tol=1e-8), test) for seed in range(3)
    )
    samples = rng.standard_normal((20_000, 1, 2))
    ours = {
        method: mc_distortion(
            quantize_chain(samples, QuantizerConfig(n_points=m, method=method), seed=1).grids[0],
            test,
        )
        for method in ("gaussian", "clvq")
    }
    # measured: gaussian / reference = 0.9993 .. 1.0006 over three seeds of this test
    assert ours["gaussian"] < 1.005 * reference, (ours, reference)
    assert ours["clvq"] > ours["gaussian"] * 1.005, ours


# ---------------------------------------------------------------------------------------------
# method="gaussian" on a chain
# ---------------------------------------------------------------------------------------------


def ncv_samples(n_runs: int, seed: int, sd0: np.ndarray | None = None) -> np.ndarray:
    """(n_runs, 6, 4) NCV trajectories, w_0 ~ N(0, diag(sd0^2)) (a known origin by default)."""
    rng = np.random.default_rng(seed)
    w0 = np.zeros((n_runs, 4)) if sd0 is None else rng.standard_normal((n_runs, 4)) * sd0
    eps = rng.standard_normal((5, n_runs, 2))
    return np.moveaxis(NCVTargetModel(DT, SIGMA).simulate(w0, eps), 0, 1)


def gaussian_chain(samples: np.ndarray, m: int = 20, seed: int = 0, **cfg):
    return quantize_chain(
        samples,
        QuantizerConfig(n_points=m, method="gaussian", fresh_samples=50_000, **cfg),
        scales=time_to_go_scales(5, DT),
        transition_matrix=NCVTargetModel(DT, SIGMA).transition,
        seed=seed,
    )


def test_gaussian_chain_with_a_known_initial_state():
    samples = ncv_samples(3000, seed=1)
    chain = gaussian_chain(samples)
    assert chain.weights[0, 0] == 1.0
    np.testing.assert_allclose(chain.grids[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(chain.weights.sum(axis=1), 1.0, atol=1e-12)
    for p in chain.transitions:
        np.testing.assert_allclose(p.sum(axis=1), 1.0, atol=1e-12)
    for t in range(6):
        assert np.all(np.isfinite(chain.grids[t]))
        np.testing.assert_array_equal(chain.nearest(t, samples[:, t]), chain.cell_of_sample[:, t])
    scales = time_to_go_scales(5, DT)
    for t in range(1, 5):  # full-rank metric: the grid is the centre unscaled
        np.testing.assert_allclose(chain.grids[t] * scales[t], chain.centers[t], rtol=1e-9)
    # t = N: no velocity in the metric; the grid velocity is E[v | cell] under the fitted law,
    # close to the cell's sample mean velocity
    cells = chain.cell_of_sample[:, 5]
    sd_v = samples[:, 5, 1].std()
    for i in np.flatnonzero(np.bincount(cells, minlength=20) >= 100):
        mean_v = samples[cells == i, 5, 1].mean()
        assert abs(chain.grids[5][i, 1] - mean_v) < 0.25 * sd_v


def test_gaussian_chain_is_seeded_and_beats_clvq_on_fresh_draws():
    sd0 = np.array([500.0, 2.0, 500.0, 2.0])
    samples = ncv_samples(5000, seed=2, sd0=sd0)
    a = gaussian_chain(samples, seed=5)
    b = gaussian_chain(samples, seed=5)
    c = gaussian_chain(samples, seed=6)
    np.testing.assert_array_equal(a.centers, b.centers)
    np.testing.assert_array_equal(a.cell_of_sample, b.cell_of_sample)
    assert not np.array_equal(a.centers[3], c.centers[3])  # anisotropic: learnt on draws
    scales = time_to_go_scales(5, DT)
    clvq = quantize_chain(
        samples,
        QuantizerConfig(n_points=20),
        scales=scales,
        transition_matrix=NCVTargetModel(DT, SIGMA).transition,
        seed=5,
    )
    fresh = ncv_samples(100_000, seed=3, sd0=sd0)
    t = 3
    x = fresh[:, t] * scales[t]
    assert mc_distortion(a.centers[t], x) < mc_distortion(clvq.centers[t], x)


def test_isotropic_law_gets_the_mapped_standard_grid():
    rng = np.random.default_rng(4)
    samples = rng.standard_normal((4000, 1, 3)) * 7.0 + 2.0
    chain = quantize_chain(samples, QuantizerConfig(n_points=15, method="gaussian"), seed=0)
    x = samples[:, 0]
    lam, vecs = np.linalg.eigh(np.cov(x, rowvar=False))
    expected = x.mean(axis=0) + (standard_normal_grid(3, 15) * np.sqrt(lam[::-1])) @ vecs[:, ::-1].T
    np.testing.assert_allclose(chain.centers[0], expected, rtol=1e-10, atol=1e-10)


def test_rank_one_law_gets_the_exact_1d_grid():
    u = np.array([1.0, 2.0, -2.0]) / 3.0
    cov = 4.0 * np.outer(u, u)
    c = gaussian_centers(
        np.ones(3), cov, 7, np.random.default_rng(0), isotropy_tol=0.0, effort=LearnEffort(0)
    )
    np.testing.assert_allclose(
        np.sort((c - 1.0) @ u), 2.0 * normal_quantizer_1d(7).points, atol=1e-12
    )
    np.testing.assert_allclose(c - 1.0, np.outer((c - 1.0) @ u, u), atol=1e-12)


def test_anisotropic_learning_beats_the_mapped_grid():
    std = np.array([10.0, 3.0, 1.0])
    m = 30
    effort = LearnEffort(clvq_samples=300_000, lloyd_iters=5, lloyd_samples=50_000)
    mapped = gaussian_centers(
        np.zeros(3), np.diag(std**2), m, np.random.default_rng(0), isotropy_tol=1e9, effort=effort
    )
    learnt = gaussian_centers(
        np.zeros(3), np.diag(std**2), m, np.random.default_rng(0), isotropy_tol=0.0, effort=effort
    )
    test = np.random.default_rng(1).standard_normal((200_000, 3)) * std
    assert mc_distortion(learnt, test) < 0.8 * mc_distortion(mapped, test)


# ---------------------------------------------------------------------------------------------
# kernels against references, cache, config
# ---------------------------------------------------------------------------------------------


def test_clvq_continued_stream_and_lloyd_step_kernels_match_numpy():
    rng = np.random.default_rng(8)
    x = rng.standard_normal((400, 3))
    ct = np.ascontiguousarray(rng.standard_normal((3, 9)))
    expected = ct.copy()
    a, n0 = 25.0, 1000.0
    for i in range(x.shape[0]):  # the CLVQ recursion, one sample at a time
        j = int(np.argmin(((x[i][:, None] - expected) ** 2).sum(axis=0)))
        expected[:, j] -= a / (a + n0 + i + 1.0) * (expected[:, j] - x[i])
    got = ct.copy()
    clvq_pass(x, got, a, n0)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)

    lab = ((x[:, :, None] - got[None]) ** 2).sum(axis=1).argmin(axis=1)
    before = float(((x - got.T[lab]) ** 2).sum(axis=1).mean())
    means = got.copy()
    for j in np.unique(lab):
        means[:, j] = x[lab == j].mean(axis=0)
    step = got.copy()
    assert lloyd_step(x, step) == pytest.approx(before, rel=1e-12)
    np.testing.assert_allclose(step, means, rtol=1e-12, atol=1e-12)


def test_standard_grid_disk_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("BOT_ENV_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(gg, "_memory", {})
    small = gg.StandardEffort(2, 20, 2, 2, 1, 10, 1000, 1000)
    monkeypatch.setattr(gg, "STANDARD_EFFORT", small)
    grid = standard_normal_grid(2, 6)
    path = tmp_path / "quantization" / f"normal_d2_m6_v{gg.GRID_VERSION}.npy"
    assert path.is_file()
    np.testing.assert_array_equal(np.load(path), grid)
    assert not grid.flags.writeable
    gg.forget_standard_grid(2, 6)
    np.testing.assert_array_equal(standard_normal_grid(2, 6), grid)  # read back
    gg.forget_standard_grid(2, 6)
    np.save(path, np.zeros((5, 2)))  # malformed: recomputed (seeded: the same grid)
    with pytest.warns(GridCacheWarning, match="malformed"):
        again = standard_normal_grid(2, 6)
    np.testing.assert_array_equal(again, grid)
    np.testing.assert_array_equal(standard_normal_grid(1, 4)[:, 0], normal_quantizer_1d(4).points)


@pytest.mark.parametrize(
    ("spec", "needle"),
    [
        ({"method": "kmeans"}, "quantizer.method"),
        ({"isotropy_tol": -0.1}, "quantizer.isotropy_tol"),
        ({"fresh_batch": 0}, "quantizer.fresh_batch"),
        ({"fresh_samples": 2.5}, "quantizer.fresh_samples"),
    ],
)
def test_gaussian_config_errors_name_the_field(spec, needle):
    with pytest.raises(ConfigError, match=needle):
        QuantizerConfig.from_dict(spec)
    cfg = QuantizerConfig.from_dict({"method": "gaussian", "fresh_samples": 1000.0})
    assert (cfg.method, cfg.fresh_samples) == ("gaussian", 1000)
