"""Tests of the target-chain quantizer (:mod:`agents.planning.quantization`).

Every reference is computed here without the module's code: brute-force nearest neighbours,
a converged Lloyd quantizer built on :func:`scipy.cluster.vq.vq`, a large fresh Monte Carlo.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import reference_lloyd
from scipy.cluster.vq import vq

from agents.planning.quantization import quantize_chain, time_to_go_scales, whitened_scales
from agents.planning.quantized_chain import QuantizedChain
from agents.planning.quantizer_config import QuantizerConfig
from bot_env.models.targets import NCVTargetModel
from bot_env.validation import ConfigError

DT = 60.0  # s
SIGMA = 0.005  # m/s^2
N_STEPS = 5


def ncv_samples(n_runs: int, seed: int, w0: np.ndarray | None = None) -> np.ndarray:
    """(n_runs, N + 1, 4) NCV trajectories from a known initial state (default the origin)."""
    rng = np.random.default_rng(seed)
    model = NCVTargetModel(DT, SIGMA)
    start = np.zeros(4) if w0 is None else np.asarray(w0, dtype=float)
    eps = rng.standard_normal((N_STEPS, n_runs, 2))
    return np.moveaxis(model.simulate(np.broadcast_to(start, (n_runs, 4)), eps), 0, 1)


def brute_nearest(points: np.ndarray, centers: np.ndarray) -> np.ndarray:
    """argmin_j |points_i - centers_j|^2 by the full distance matrix (ties: lowest j)."""
    d2 = ((points[:, None, :] - centers[None, :, :]) ** 2).sum(axis=2)
    return d2.argmin(axis=1)


def ncv_chain(n_runs: int = 3000, n_points: int = 30, seed: int = 0) -> QuantizedChain:
    samples = ncv_samples(n_runs, seed=1)
    return quantize_chain(
        samples,
        QuantizerConfig(n_points=n_points),
        scales=time_to_go_scales(N_STEPS, DT),
        transition_matrix=NCVTargetModel(DT, SIGMA).transition,
        seed=seed,
    )


# ---------------------------------------------------------------------------------------------
# configuration
# ---------------------------------------------------------------------------------------------


def test_config_defaults_and_from_dict():
    assert QuantizerConfig() == QuantizerConfig.from_dict({})
    cfg = QuantizerConfig.from_dict({"n_points": 50.0, "lloyd_iters": 0, "gamma_scale": 20})
    assert (cfg.n_points, cfg.lloyd_iters, cfg.gamma_scale, cfg.n_runs) == (50, 0, 20.0, 20_000)
    assert isinstance(cfg.n_points, int)


@pytest.mark.parametrize(
    ("spec", "needle"),
    [
        ({"n_points": 0}, "quantizer.n_points"),
        ({"n_points": 2.5}, "quantizer.n_points"),
        ({"n_runs": -3}, "quantizer.n_runs"),
        ({"gamma_scale": 0.0}, "quantizer.gamma_scale"),
        ({"gamma_scale": "big"}, "quantizer.gamma_scale"),
        ({"lloyd_iters": -1}, "quantizer.lloyd_iters"),
        ({"n_point": 10}, "unknown key"),
        (["n_points"], "quantizer"),
    ],
)
def test_config_errors_name_the_field(spec, needle):
    with pytest.raises(ConfigError, match=needle):
        QuantizerConfig.from_dict(spec)


def test_config_error_uses_given_field_and_constructor_checks():
    with pytest.raises(ConfigError, match=r"planner\.quant\.n_points: got 0"):
        QuantizerConfig.from_dict({"n_points": 0}, field="planner.quant")
    with pytest.raises(ConfigError, match="lloyd_iters"):
        QuantizerConfig(lloyd_iters=-2)


def test_bad_inputs_are_rejected():
    samples = ncv_samples(100, seed=0)
    cfg = QuantizerConfig(n_points=5)
    with pytest.raises(ValueError, match="samples"):
        quantize_chain(samples[:, :, 0], cfg)
    with pytest.raises(ValueError, match="scales"):
        quantize_chain(samples, cfg, scales=np.ones((N_STEPS, 4)))
    with pytest.raises(ValueError, match="non-negative"):
        quantize_chain(samples, cfg, scales=-np.ones((N_STEPS + 1, 4)))
    with pytest.raises(ValueError, match="transition_matrix"):
        quantize_chain(samples, cfg, transition_matrix=np.eye(3))
    with pytest.raises(TypeError, match="QuantizerConfig"):
        quantize_chain(samples, {"n_points": 5})


# ---------------------------------------------------------------------------------------------
# probabilities
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("with_f", [True, False])
def test_rows_sum_to_one_with_known_initial_state(with_f):
    m = 40
    chain = quantize_chain(
        ncv_samples(2000, seed=1),
        QuantizerConfig(n_points=m),
        scales=time_to_go_scales(N_STEPS, DT),
        transition_matrix=NCVTargetModel(DT, SIGMA).transition if with_f else None,
    )
    assert chain.weights.shape == (N_STEPS + 1, m)
    np.testing.assert_allclose(chain.weights.sum(axis=1), 1.0, atol=1e-12)
    # known initial state: all mass on the first of the coinciding points, the rest empty
    assert chain.weights[0, 0] == 1.0
    assert np.all(chain.grids[0] == 0.0)
    assert len(chain.transitions) == N_STEPS
    for p in chain.transitions:
        assert p.shape == (m, m)
        assert np.all(p >= 0)
        np.testing.assert_allclose(p.sum(axis=1), 1.0, atol=1e-12)
    for t in range(N_STEPS + 1):
        assert np.all(np.isfinite(chain.grids[t]))
    # later grids are not degenerate: the warm start F grid_0 (all equal) was re-seeded
    assert np.all(chain.weights[1:] > 0)
    assert np.all(np.isfinite(chain.distortion))
    assert chain.distortion[0] == 0.0


def test_empty_cells_point_at_the_nearest_propagated_point():
    """M larger than the number of distinct samples at every t: many empty cells."""
    rng = np.random.default_rng(3)
    values = rng.normal(size=(6, 3, 2))  # 6 distinct states per time
    pick = rng.integers(0, 6, size=(500, 3))
    samples = values[pick, np.arange(3)[None, :]]  # (500, 3, 2)
    f = np.array([[1.0, 0.5], [0.0, 1.0]])
    chain = quantize_chain(samples, QuantizerConfig(n_points=10), transition_matrix=f, seed=2)
    np.testing.assert_allclose(chain.weights.sum(axis=1), 1.0, atol=1e-12)
    assert np.all((chain.weights > 0).sum(axis=1) <= 6)
    for t, p in enumerate(chain.transitions):
        np.testing.assert_allclose(p.sum(axis=1), 1.0, atol=1e-12)
        empty = np.flatnonzero(chain.weights[t] == 0)
        assert empty.size >= 4
        target = brute_nearest(chain.grids[t][empty] @ f.T, chain.centers[t + 1])
        np.testing.assert_array_equal(p[empty].argmax(axis=1), target)
        np.testing.assert_array_equal(p[empty].max(axis=1), 1.0)
    # the counted transition of non-empty rows equals the frequency of pairs
    i, j = chain.cell_of_sample[:, 0], chain.cell_of_sample[:, 1]
    a = chain.weights[0].argmax()
    expected = np.bincount(j[i == a], minlength=10) / np.sum(i == a)
    np.testing.assert_allclose(chain.transitions[0][a], expected)


def test_grids_are_cell_means_and_weights_are_frequencies():
    samples = ncv_samples(3000, seed=4)
    scales = time_to_go_scales(N_STEPS, DT)  # velocity scale 0 at t = N
    chain = quantize_chain(samples, QuantizerConfig(n_points=20, lloyd_iters=1), scales=scales)
    for t in range(1, N_STEPS + 1):
        cells = chain.cell_of_sample[:, t]
        for i in range(20):
            inside = samples[cells == i, t]
            assert inside.shape[0] > 0
            np.testing.assert_allclose(chain.grids[t][i], inside.mean(axis=0), rtol=1e-10)
            assert chain.weights[t, i] == inside.shape[0] / 3000
        d2 = (((samples[:, t] - chain.grids[t][cells]) * scales[t]) ** 2).sum(axis=1)
        # distortion is measured to the Voronoi centres, close to the cell means after Lloyd
        assert chain.distortion[t] == pytest.approx(d2.mean(), rel=0.02)
    # the terminal velocity is not in the metric, yet the grid holds the cell-mean velocity
    assert np.ptp(chain.grids[N_STEPS][:, 1]) > 0


def test_counted_and_chained_transitions():
    chain = ncv_chain()
    np.testing.assert_array_equal(chain.transition_between(1, 2), chain.transitions[1])
    direct = chain.transition_between(0, N_STEPS)
    np.testing.assert_allclose(direct.sum(axis=1), 1.0, atol=1e-12)
    # from the single cell of a known state, the direct row is the frequency of the last cell
    np.testing.assert_allclose(direct[0], chain.weights[N_STEPS], atol=1e-12)
    chained = chain.chained_transition(0, N_STEPS)
    np.testing.assert_allclose(chain.weights[0] @ chained, chain.weights[N_STEPS], atol=1e-12)
    np.testing.assert_allclose(chain.transition_between(2, 2)[chain.weights[2] > 0].max(1), 1.0)
    with pytest.raises(ValueError, match="t0 <= t1"):
        chain.transition_between(3, 2)
    with pytest.raises(ValueError, match=r"\[0, 5\]"):
        chain.nearest(6, np.zeros(4))


def test_from_cells_counts_the_same_weights_and_transitions():
    # a chain rebuilt from its grids and cells alone: weights and transitions counted again
    samples = ncv_samples(2000, seed=9, w0=np.array([0.0, 1.0, 0.0, -1.0]))
    f = NCVTargetModel(DT, SIGMA).transition
    chain = quantize_chain(
        samples,
        QuantizerConfig(n_points=12),
        scales=time_to_go_scales(N_STEPS, DT),
        transition_matrix=f,
        seed=3,
    )
    again = QuantizedChain.from_cells(
        chain.grids,
        chain.cell_of_sample,
        distortion=chain.distortion,
        scales=chain.scales,
        samples=chain.samples,
        centers=chain.centers,
        transition_matrix=f,
    )
    np.testing.assert_array_equal(again.weights, chain.weights)
    assert len(again.transitions) == N_STEPS
    for t in range(N_STEPS):
        np.testing.assert_array_equal(again.transitions[t], chain.transitions[t])
        np.testing.assert_array_equal(again.transitions[t], chain.transition_between(t, t + 1))


# ---------------------------------------------------------------------------------------------
# nearest, determinism
# ---------------------------------------------------------------------------------------------


def test_nearest_matches_brute_force():
    samples = ncv_samples(4000, seed=5)
    scales = time_to_go_scales(N_STEPS, DT)
    chain = quantize_chain(samples, QuantizerConfig(n_points=25), scales=scales)
    rng = np.random.default_rng(6)
    for t in range(N_STEPS + 1):
        w = samples[rng.integers(0, 4000, 300), t] + rng.normal(0, 20.0, (300, 4))
        expected = brute_nearest(w * scales[t], chain.centers[t])
        np.testing.assert_array_equal(chain.nearest(t, w), expected)
        np.testing.assert_array_equal(chain.nearest(t, samples[:, t]), chain.cell_of_sample[:, t])
        assert chain.nearest(t, w[0]) == expected[0]
        assert isinstance(chain.nearest(t, w[0]), int)
        assert chain.nearest(t, w.reshape(30, 10, 4)).shape == (30, 10)
    # the centres are close to the scaled grid points (cell means) after the Lloyd passes:
    # the gap is the move a further Lloyd pass would make (measured: max 7% of the rms radius)
    t = 3
    gap = np.linalg.norm(chain.centers[t] - chain.grids[t] * scales[t], axis=1)
    assert gap.max() < 0.2 * np.sqrt(chain.distortion[t])


def test_deterministic_with_seed_and_seeds_differ():
    samples = ncv_samples(3000, seed=7)
    kw = {"scales": time_to_go_scales(N_STEPS, DT), "transition_matrix": np.eye(4)}
    a = quantize_chain(samples, QuantizerConfig(n_points=30), seed=11, **kw)
    b = quantize_chain(samples, QuantizerConfig(n_points=30), seed=11, **kw)
    c = quantize_chain(samples, QuantizerConfig(n_points=30), seed=12, **kw)
    for t in range(N_STEPS + 1):
        np.testing.assert_array_equal(a.grids[t], b.grids[t])
    for t in range(N_STEPS):
        np.testing.assert_array_equal(a.transitions[t], b.transitions[t])
    np.testing.assert_array_equal(a.cell_of_sample, b.cell_of_sample)
    assert not np.array_equal(a.grids[3], c.grids[3])


def test_whitened_scales():
    samples = ncv_samples(500, seed=8)
    s = whitened_scales(samples)
    assert s.shape == (N_STEPS + 1, 4)
    assert np.all(s[0] == 0.0)  # known initial state
    np.testing.assert_allclose(s[2], 1.0 / samples[:, 2].std(axis=0))
    ttg = time_to_go_scales(3, 10.0, n_targets=2)
    np.testing.assert_array_equal(ttg[1], [1, 20, 1, 20, 1, 20, 1, 20])
    np.testing.assert_array_equal(ttg[3], [1, 0, 1, 0, 1, 0, 1, 0])


# ---------------------------------------------------------------------------------------------
# quality: Gaussian against Lloyd, Zador rate
# ---------------------------------------------------------------------------------------------


def test_distortion_follows_zador_and_matches_converged_lloyd():
    rng = np.random.default_rng(9)
    test = rng.standard_normal((200_000, 2))

    def distortion(points: np.ndarray) -> float:
        return float(np.mean(vq(test, points, check_finite=False)[1] ** 2))

    ms = np.array([10, 20, 40, 80])
    ours = []
    for m in ms:
        train = rng.standard_normal((50_000, 1, 2))
        chain = quantize_chain(train, QuantizerConfig(n_points=int(m)), seed=int(m))
        ours.append(distortion(chain.grids[0]))
    slope = np.polyfit(np.log(ms), np.log(ours), 1)[0]
    # Zador: D ~ M^(-2/d) = M^-1 for d = 2 (the Gaussian approaches it from above: ~ -0.93 here)
    assert -1.1 < slope < -0.85, slope

    big = rng.standard_normal((150_000, 2))
    ref = min(distortion(reference_lloyd(big, 20, seed)) for seed in range(3))
    # known value for the optimal 20-point quantizer of N(0, I2): about 0.1771
    assert 0.170 < ref < 0.180
    excess = ours[1] / ref - 1.0
    # measured 0.88% (over seeds 0.0-1.2%: Lloyd's local optima for M = 20 differ by ~1%)
    assert excess < 0.015, excess


# ---------------------------------------------------------------------------------------------
# quality: the NCV tree converges
# ---------------------------------------------------------------------------------------------


def test_ncv_tree_expectation_converges_to_monte_carlo():
    """E|pos_N| through the tree -> E|pos_N| by a fresh Monte Carlo as M grows."""
    fresh = ncv_samples(1_000_000, seed=100)[:, N_STEPS]
    mc = float(np.hypot(fresh[:, 0], fresh[:, 2]).mean())
    # sanity of the reference: |pos_N| is Rayleigh with sigma = T^2 sigma_eps sqrt(sum (j+1/2)^2)
    sigma_pos = DT**2 * SIGMA * math.sqrt(sum((j + 0.5) ** 2 for j in range(N_STEPS)))
    assert mc == pytest.approx(sigma_pos * math.sqrt(math.pi / 2), rel=2e-3)

    samples = ncv_samples(20_000, seed=1)
    errors = {}
    for m in (10, 40, 100, 160):
        chain = quantize_chain(
            samples,
            QuantizerConfig(n_points=m),
            scales=time_to_go_scales(N_STEPS, DT),
            transition_matrix=NCVTargetModel(DT, SIGMA).transition,
        )
        g = chain.grids[N_STEPS]
        value = chain.weights[0] @ chain.chained_transition(0, N_STEPS) @ np.hypot(g[:, 0], g[:, 2])
        errors[m] = abs(value - mc) / mc
    # measured: 5.8%, 1.8%, 0.81% (default M = 100), 0.54%: the Jensen bias of f at grid points
    assert errors[10] > errors[40] > errors[160]
    assert errors[10] > 0.02
    assert errors[100] < 0.01
    assert errors[160] < 0.006


# ---------------------------------------------------------------------------------------------
# the default path (method="clvq") is today's Algorithm 1, unchanged by the other options
# ---------------------------------------------------------------------------------------------


def reference_default_chain(
    samples: np.ndarray, cfg: QuantizerConfig, scales: np.ndarray, f: np.ndarray | None, seed: int
) -> tuple[np.ndarray, list[np.ndarray], np.ndarray]:
    """Algorithm 1 as documented, in plain numpy (samples all distinct): (centres, grids, cells).

    Start: ``M`` samples of a random permutation (``t = 0`` or no ``F``), else ``F grid_{t-1}``
    scaled; CLVQ over the samples in order with ``gamma_n = A / (A + n)``; Lloyd passes; cells
    by nearest centre; grids = cell means. Distances are accumulated coordinate by coordinate
    and sums sample by sample, the kernels' order, so the results agree to the last bit.
    """
    rng = np.random.default_rng(seed)
    n, n_times, d = samples.shape
    m, a = cfg.n_points, cfg.gamma_scale * cfg.n_points
    centres, grids, cells = [], [], np.empty((n, n_times), dtype=np.int64)

    def nearest(x: np.ndarray, c: np.ndarray) -> np.ndarray:
        acc = np.zeros((x.shape[0], m))
        for k in range(d):
            acc += (x[:, k, None] - c[None, :, k]) ** 2
        return acc.argmin(axis=1)

    for t in range(n_times):
        x = samples[:, t] * scales[t]
        if t == 0 or f is None:
            c = x[rng.permutation(n)[:m]].copy()
        else:
            c = (grids[-1] @ f.T) * scales[t]
        for i in range(n):
            acc = np.zeros(m)
            for k in range(d):
                acc += (x[i, k] - c[:, k]) ** 2
            j = int(np.argmin(acc))
            c[j] -= a / (a + i + 1.0) * (c[j] - x[i])
        for _ in range(cfg.lloyd_iters):
            lab = nearest(x, c)
            counts = np.bincount(lab, minlength=m)
            for k in range(d):
                sums = np.bincount(lab, x[:, k], minlength=m)
                c[counts > 0, k] = sums[counts > 0] / counts[counts > 0]
        cells[:, t] = nearest(x, c)
        counts = np.bincount(cells[:, t], minlength=m)
        assert np.all(counts > 0)
        means = np.stack(
            [np.bincount(cells[:, t], samples[:, t, k], minlength=m) for k in range(d)], axis=1
        )
        centres.append(c)
        grids.append(means / counts[:, None])
    return np.stack(centres), grids, cells


@pytest.mark.parametrize("with_f", [False, True])
def test_default_path_is_algorithm_1_unchanged(with_f):
    sd0 = np.array([300.0, 1.0, 300.0, 1.0])  # spread initial law: every sample distinct
    w0 = np.random.default_rng(12).standard_normal((1200, 4)) * sd0
    samples = ncv_samples(1200, seed=13, w0=np.zeros(4))[:, :3] + w0[:, None, :]
    scales = time_to_go_scales(2, DT)
    f = NCVTargetModel(DT, SIGMA).transition if with_f else None
    cfg = QuantizerConfig(n_points=12, lloyd_iters=2, gamma_scale=5.0)
    chain = quantize_chain(samples, cfg, scales=scales, transition_matrix=f, seed=4)
    centres, grids, cells = reference_default_chain(samples, cfg, scales, f, seed=4)
    np.testing.assert_array_equal(chain.centers, centres)
    np.testing.assert_array_equal(chain.cell_of_sample, cells)
    for t in range(3):
        np.testing.assert_allclose(chain.grids[t], grids[t], rtol=1e-13, atol=1e-10)
    # the options of method="gaussian" do not reach the default path
    other = QuantizerConfig(
        n_points=12,
        lloyd_iters=2,
        gamma_scale=5.0,
        method="clvq",
        fresh_samples=7,
        fresh_batch=3,
        isotropy_tol=9.0,
    )
    again = quantize_chain(samples, other, scales=scales, transition_matrix=f, seed=4)
    np.testing.assert_array_equal(again.centers, chain.centers)
    for t in range(2):
        np.testing.assert_array_equal(again.transitions[t], chain.transitions[t])
    np.testing.assert_array_equal(again.distortion, chain.distortion)
    assert QuantizerConfig().method == "clvq"
