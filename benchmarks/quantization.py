"""Quality and cost of the target-chain quantizer (:mod:`agents.planning.quantization`).

    python benchmarks/quantization.py                  # tables 1-4
    python benchmarks/quantization.py --json out.json  # also write the rows
    python benchmarks/quantization.py --part optimality --part planner_law  # tables 5-6

1. Metric: on an NCV chain (T = 60 s, N = 5, known initial state at the origin, sigma_eps such
   that E|pos_5| = 841 m), the error of E|pos_5| through the tree from t = 0 and the mean error
   of the conditional value E[|pos_5| | w_2] read at the cell of fresh test points w_2, for the
   raw, whitened and time-to-go metrics and M in {25, 100}. The exact values are analytic:
   |pos| of an isotropic 2-D Gaussian is Rice distributed.
2. CLVQ step: excess distortion (fresh test set) over a converged Lloyd quantizer of N(0, I_4),
   M = 100, for gamma_scale in {1, 10, 20} and 0 / 3 / 10 Lloyd passes.
3. Chaining vs direct counting: E[|pos_5| | w_0] through the product of one-step matrices vs
   the directly counted ``transition_between(0, 5)``, from a spread initial law.
4. Time of :func:`quantize_chain` for a few (NR, N, d, M), after compilation.
5. Optimality (``--part optimality``): out-of-sample distortion of the grid of ``N(0, I_d)``
   (d = 1, 2, 4, 8; M = 50 .. 500; NR = 20,000 samples as in the planner) against the best
   known: the exact optimum for d = 1 (:func:`normal_quantizer_1d`, and the exact distortion
   of every 1-D grid in closed form); for d >= 2 the best of ``--restarts`` long runs
   (:data:`REFERENCE_EFFORT`, far more than either method), on the same 10^6 fresh test
   points. Methods: the default CLVQ, ``method="gaussian"`` (the mapped cached grid), and
   ``method="gaussian"`` forced onto its anisotropic path (``isotropy_tol=0``: CLVQ + Lloyd
   on fresh draws). The reference grids are cached on disk (``$BOT_ENV_CACHE_DIR``).
6. Planner law (``--part planner_law``): the same on the laws of the planner's chain (NCV,
   spread initial law of table 3, time-to-go metric: anisotropic), per time, against a long
   run on each exact law.
7. Planner decisions (``--part planner_decisions``): scenario 3, improved mode: agreement of
   the first moves chosen with either quantizer, against the agreement between two seeds.

Values are means over a few seeds; everything is seeded.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
from common import print_table, write_json  # benchmarks/common.py: JSON, tables
from scipy.special import i0e, i1e

from agents.planning import gaussian_grids as gg
from agents.planning import vq_kernels as vq
from agents.planning.normal_1d import normal_distortion_1d, normal_quantizer_1d
from agents.planning.quantization import quantize_chain, time_to_go_scales, whitened_scales
from agents.planning.quantizer_config import QuantizerConfig
from bot_env.models.targets import NCVTargetModel
from bot_env.paths import cache_dir

DT = 60.0  # s
N_STEPS = 5
TARGET_MEAN = 841.0  # m, E|pos_5| from rest at the origin
# from rest, sigma_pos = T^2 sigma_eps sqrt(sum_{j<N} (j + 1/2)^2) and E|pos| = sigma_pos sqrt(pi/2)
SIGMA_EPS = TARGET_MEAN / (
    math.sqrt(math.pi / 2) * DT**2 * math.sqrt(sum((j + 0.5) ** 2 for j in range(N_STEPS)))
)
N_TEST = 2000


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------


def rice_mean(nu: np.ndarray, s: float) -> np.ndarray:
    """E|X| for X ~ N(mu, s^2 I_2), |mu| = nu (m): ``s sqrt(pi/2) L_{1/2}(-nu^2 / 2 s^2)``."""
    u = np.asarray(nu, dtype=float) ** 2 / (4.0 * s * s)
    return s * math.sqrt(math.pi / 2) * ((1.0 + 2.0 * u) * i0e(u) + 2.0 * u * i1e(u))


def simulate(model: NCVTargetModel, w0: np.ndarray, steps: int, seed: int) -> np.ndarray:
    """(NR, steps + 1, 4) trajectories from the initial states ``w0`` (NR, 4)."""
    rng = np.random.default_rng(seed)
    eps = rng.standard_normal((steps, w0.shape[0], 2))
    return np.moveaxis(model.simulate(w0, eps), 0, 1)


def conditional_abs_pos(model: NCVTargetModel, w: np.ndarray, steps: int) -> np.ndarray:
    """Exact E[|pos_{t+steps}| | w_t = w] for states ``w`` (K, 4)."""
    mean = w @ np.linalg.matrix_power(model.transition, steps).T
    _, cov = model.moments(np.zeros(4), np.zeros((4, 4)), steps)
    return rice_mean(np.hypot(mean[:, 0], mean[:, 2]), math.sqrt(cov[0, 0]))


def abs_pos(w: np.ndarray) -> np.ndarray:
    """|pos| (m) of states (..., 4)."""
    return np.hypot(w[..., 0], w[..., 2])


def metric_scales(name: str, samples: np.ndarray) -> np.ndarray:
    """The (N + 1, d) metric named ``name``."""
    if name == "raw":
        return np.ones(samples.shape[1:])
    if name == "whitened":
        return whitened_scales(samples)
    return time_to_go_scales(samples.shape[1] - 1, DT, samples.shape[2] // 4)


# --------------------------------------------------------------------------------------------
# 1. metric
# --------------------------------------------------------------------------------------------


def bench_metric(n_runs: int, seeds: int) -> list[dict]:
    model = NCVTargetModel(DT, SIGMA_EPS)
    _, cov = model.moments(np.zeros(4), np.zeros((4, 4)), N_STEPS)
    exact = math.sqrt(cov[0, 0]) * math.sqrt(math.pi / 2)
    t_test = 2
    test = simulate(model, np.zeros((N_TEST, 4)), t_test, seed=10_000)[:, t_test]
    exact_cond = conditional_abs_pos(model, test, N_STEPS - t_test)
    rows = []
    for metric in ("raw", "whitened", "time-to-go"):
        for m in (25, 100):
            acc: dict[str, list[float]] = {"err0": [], "cond": [], "cond_avg": [], "floor": []}
            for seed in range(seeds):
                samples = simulate(model, np.zeros((n_runs, 4)), N_STEPS, seed=seed)
                chain = quantize_chain(
                    samples,
                    QuantizerConfig(n_points=m),
                    scales=metric_scales(metric, samples),
                    transition_matrix=model.transition,
                    seed=seed,
                )
                f_grid = abs_pos(chain.grids[N_STEPS])
                f_avg = chain.cell_average(N_STEPS, abs_pos(samples[:, N_STEPS]), f_grid)
                p0 = chain.weights[0] @ chain.chained_transition(0, N_STEPS)
                acc["err0"].append((p0 @ f_grid - exact) / exact)
                p2 = chain.chained_transition(t_test, N_STEPS)
                cells = chain.nearest(t_test, test)
                acc["cond"].append(np.mean(np.abs((p2 @ f_grid)[cells] - exact_cond)))
                acc["cond_avg"].append(np.mean(np.abs((p2 @ f_avg)[cells] - exact_cond)))
                # resolution floor: the exact conditional value averaged over each t = 2 cell
                floor = chain.cell_average(
                    t_test, conditional_abs_pos(model, samples[:, t_test], N_STEPS - t_test), 0.0
                )
                acc["floor"].append(np.mean(np.abs(floor[cells] - exact_cond)))
            rows.append(
                {
                    "metric": metric,
                    "M": m,
                    "rel_err_t0": float(np.mean(acc["err0"])),
                    "cond_err_t2_m": float(np.mean(acc["cond"])),
                    "cond_err_t2_cellavg_m": float(np.mean(acc["cond_avg"])),
                    "cond_floor_t2_m": float(np.mean(acc["floor"])),
                    "exact_E_abs_pos5_m": exact,
                }
            )
    print_table(
        f"1. Metric (NCV, T = {DT:g} s, N = {N_STEPS}, sigma_eps = {SIGMA_EPS:.5f} m/s^2, "
        f"exact E|pos_5| = {exact:.1f} m, NR = {n_runs}, {seeds} seeds; conditional errors over "
        f"{N_TEST} fresh w_2; floor = exact value averaged over the cell of w_2)",
        ["metric", "M", "E|pos5| rel err", "cond err (m)", "cond err cell-avg f (m)", "floor (m)"],
        [
            [
                r["metric"],
                str(r["M"]),
                f"{100 * r['rel_err_t0']:+.2f}%",
                f"{r['cond_err_t2_m']:.1f}",
                f"{r['cond_err_t2_cellavg_m']:.1f}",
                f"{r['cond_floor_t2_m']:.1f}",
            ]
            for r in rows
        ],
    )
    for m in (25, 100):
        best = min((r for r in rows if r["M"] == m), key=lambda r: r["cond_err_t2_m"])
        print(f"   M = {m}: lowest conditional error with the {best['metric']} metric")
    return rows


# --------------------------------------------------------------------------------------------
# 2. CLVQ step
# --------------------------------------------------------------------------------------------


def fresh_distortion(points: np.ndarray, test: np.ndarray) -> float:
    idx = np.empty(test.shape[0], dtype=np.int64)
    return float(vq.assign(test, np.ascontiguousarray(points.T), idx).mean())


def bench_clvq(n_runs: int, seeds: int, ref_runs: int) -> list[dict]:
    d, m = 4, 100
    rng = np.random.default_rng(20_000)
    test = rng.standard_normal((200_000, d))
    big = rng.standard_normal((ref_runs, 1, d))
    ref = min(
        fresh_distortion(
            quantize_chain(big, QuantizerConfig(n_points=m, lloyd_iters=150), seed=s).grids[0],
            test,
        )
        for s in range(2)
    )
    rows = []
    for nr in (n_runs, 5 * n_runs):  # the default NR, and 5x more
        for gamma in (1.0, 10.0, 20.0):
            row: dict = {"NR": nr, "gamma_scale": gamma}
            for lloyd in (0, 3, 10):
                ex, ex_train = [], []
                for seed in range(seeds):
                    x = np.random.default_rng(seed).standard_normal((nr, 1, d))
                    cfg = QuantizerConfig(n_points=m, gamma_scale=gamma, lloyd_iters=lloyd)
                    chain = quantize_chain(x, cfg, seed=seed)
                    ex.append(fresh_distortion(chain.grids[0], test) / ref - 1.0)
                    ex_train.append(chain.distortion[0] / ref - 1.0)
                row[f"excess_lloyd{lloyd}"] = float(np.mean(ex))
                row[f"train_excess_lloyd{lloyd}"] = float(np.mean(ex_train))
            rows.append(row)
    print_table(
        f"2. CLVQ step: excess distortion over converged Lloyd (N(0, I_{d}), M = {m}, "
        f"reference {ref:.5f} from {ref_runs} samples x 150 Lloyd passes; excess on a fresh "
        f"test set of 2e5, and in-sample; {seeds} seeds)",
        ["NR", "gamma_scale", "lloyd 0", "lloyd 3", "lloyd 10", "in-sample lloyd 0 / 3"],
        [
            [
                str(r["NR"]),
                f"{r['gamma_scale']:g}",
                *(f"{100 * r[f'excess_lloyd{k}']:+.2f}%" for k in (0, 3, 10)),
                f"{100 * r['train_excess_lloyd0']:+.2f}% / {100 * r['train_excess_lloyd3']:+.2f}%",
            ]
            for r in rows
        ],
    )
    return rows


# --------------------------------------------------------------------------------------------
# 3. chaining vs direct counting
# --------------------------------------------------------------------------------------------


def bench_chaining(n_runs: int, seeds: int) -> list[dict]:
    model = NCVTargetModel(DT, SIGMA_EPS)
    sd0 = np.array([500.0, 2.0, 500.0, 2.0])  # spread initial law (m, m/s)
    test = np.random.default_rng(30_000).standard_normal((N_TEST, 4)) * sd0
    exact = conditional_abs_pos(model, test, N_STEPS)
    rows = []
    for m in (25, 100):
        acc: dict[str, list[float]] = {"chain": [], "direct": [], "cell": []}
        for seed in range(seeds):
            w0 = np.random.default_rng(seed + 1000).standard_normal((n_runs, 4)) * sd0
            samples = simulate(model, w0, N_STEPS, seed=seed)
            chain = quantize_chain(
                samples,
                QuantizerConfig(n_points=m),
                scales=time_to_go_scales(N_STEPS, DT),
                transition_matrix=model.transition,
                seed=seed,
            )
            f_grid = abs_pos(chain.grids[N_STEPS])
            cells = chain.nearest(0, test)
            chained = chain.chained_transition(0, N_STEPS) @ f_grid
            direct = chain.transition_between(0, N_STEPS) @ f_grid
            # the best a cell can do: the exact value averaged over the training samples in it
            cell_exact = chain.cell_average(
                0, conditional_abs_pos(model, samples[:, 0], N_STEPS), np.zeros(m)
            )
            acc["chain"].append(np.mean(np.abs(chained[cells] - exact)))
            acc["direct"].append(np.mean(np.abs(direct[cells] - exact)))
            acc["cell"].append(np.mean(np.abs(cell_exact[cells] - exact)))
        rows.append(
            {
                "M": m,
                "chained_err_m": float(np.mean(acc["chain"])),
                "direct_err_m": float(np.mean(acc["direct"])),
                "cell_floor_err_m": float(np.mean(acc["cell"])),
                "mean_exact_m": float(exact.mean()),
            }
        )
    var0 = ", ".join(f"{v:g}" for v in sd0**2)
    print_table(
        f"3. E[|pos_5| | w_0] from the cell of w_0: chained one-step matrices vs direct count "
        f"(w_0 ~ N(0, diag({var0})), time-to-go metric, NR = {n_runs}, {seeds} seeds, "
        f"mean exact value {exact.mean():.0f} m; floor = exact value averaged over the cell)",
        ["M", "chained err (m)", "direct err (m)", "cell floor (m)"],
        [
            [
                str(r["M"]),
                f"{r['chained_err_m']:.1f}",
                f"{r['direct_err_m']:.1f}",
                f"{r['cell_floor_err_m']:.1f}",
            ]
            for r in rows
        ],
    )
    return rows


# --------------------------------------------------------------------------------------------
# 4. time
# --------------------------------------------------------------------------------------------


def measure_compile() -> dict:
    """Time of the first (tiny) call: numba compile, or loading its disk cache."""
    tiny = np.random.default_rng(0).standard_normal((50, 3, 4))
    t0 = time.perf_counter()
    chain = quantize_chain(tiny, QuantizerConfig(n_points=5))
    chain.nearest(1, tiny[:, 1])
    first = time.perf_counter() - t0
    hits = sum(sum(k.stats.cache_hits.values()) for k in (vq.assign, vq.clvq_pass, vq.lloyd_passes))
    return {"first_call_s": first, "from_disk_cache": bool(hits)}


def bench_time(repeats: int, compile_info: dict) -> list[dict]:
    first, hits = compile_info["first_call_s"], compile_info["from_disk_cache"]
    model = NCVTargetModel(DT, 0.005)
    rows = []
    for nr, n, d, m in (
        (20_000, 5, 4, 50),
        (20_000, 5, 4, 100),
        (20_000, 5, 4, 200),
        (50_000, 40, 8, 100),
    ):
        n_targets = d // 4
        samples = np.concatenate(
            [simulate(model, np.zeros((nr, 4)), n, seed=k) for k in range(n_targets)], axis=2
        )
        f = np.kron(np.eye(n_targets), model.transition)
        scales = time_to_go_scales(n, DT, n_targets)
        times = []
        for _ in range(repeats if nr * n < 1e6 else 1):
            t0 = time.perf_counter()
            quantize_chain(samples, QuantizerConfig(n_points=m), scales=scales, transition_matrix=f)
            times.append(time.perf_counter() - t0)
        rows.append({"NR": nr, "N": n, "d": d, "M": m, "seconds": min(times)})
    print_table(
        f"4. quantize_chain time (default CLVQ + 3 Lloyd passes, time-to-go metric, best of "
        f"{repeats}); first call {first:.2f} s "
        f"({'numba disk cache' if hits else 'numba compile'})",
        ["NR", "N", "d", "M", "seconds", "us / (sample x t x pass)"],
        [
            [
                str(r["NR"]),
                str(r["N"]),
                str(r["d"]),
                str(r["M"]),
                f"{r['seconds']:.3f}",
                f"{1e6 * r['seconds'] / (r['NR'] * (r['N'] + 1) * 5):.3f}",
            ]
            for r in rows
        ],
    )
    return rows


# --------------------------------------------------------------------------------------------
# 5. optimality on N(0, I_d)
# --------------------------------------------------------------------------------------------

#: the reference runs for d >= 2 (per restart, from k-means++): 30,000 M CLVQ draws, then 400
#: Lloyd passes on fresh batches of max(400 M, 1e5) draws, the last 100 averaged (for M = 100:
#: 4.3e7 draws per restart; the cached standard grid uses 1.9e7 over all its restarts)
REFERENCE_EFFORT = {"clvq_per_point": 30_000, "lloyd_iters": 400, "batch_per_point": 400}
REFERENCE_MIN_BATCH = 100_000
REFERENCE_AVERAGE = 100
REFERENCE_VERSION = 2


def grid_distortion(points: np.ndarray, test: np.ndarray | None) -> float:
    """Distortion of a grid (M, d); d = 1: exact (closed form), else on ``test`` (n, d)."""
    if points.shape[1] == 1:
        return normal_distortion_1d(points[:, 0])
    assert test is not None
    return fresh_distortion(np.ascontiguousarray(points), test)


def reference_grid(d: int, m: int, restart: int) -> tuple[np.ndarray, float]:
    """One reference run for N(0, I_d) (cached on disk); returns the grid and its time (s)."""
    path = cache_dir() / "quantization" / f"reference_d{d}_m{m}_r{restart}_v{REFERENCE_VERSION}.npy"
    if path.is_file():
        return np.load(path), float("nan")
    effort = gg.LearnEffort(
        clvq_samples=REFERENCE_EFFORT["clvq_per_point"] * m,
        lloyd_iters=REFERENCE_EFFORT["lloyd_iters"],
        lloyd_samples=max(REFERENCE_EFFORT["batch_per_point"] * m, REFERENCE_MIN_BATCH),
        average_last=REFERENCE_AVERAGE,
    )
    t0 = time.perf_counter()
    grid = gg.learn_gaussian_grid(np.ones(d), m, effort, np.random.default_rng([77, d, m, restart]))
    seconds = time.perf_counter() - t0
    path.parent.mkdir(parents=True, exist_ok=True)
    np.save(path, grid)
    return grid, seconds


def bench_optimality(
    dims: list[int], sizes: list[int], n_runs: int, seeds: int, restarts: int, n_test: int
) -> list[dict]:
    rows = []
    for d in dims:
        test = None if d == 1 else np.random.default_rng([40_000, d]).standard_normal((n_test, d))
        for m in sizes:
            gg.forget_standard_grid(d, m)
            t0 = time.perf_counter()
            # the one-time build of the cached grid (then served from memory below)
            standard = gg.standard_normal_grid(d, m, disk_cache=False)
            build = time.perf_counter() - t0
            if d == 1:
                best, ref_note = normal_quantizer_1d(m).distortion, "exact"
            else:
                refs = [reference_grid(d, m, r) for r in range(restarts)]
                ref_d = [grid_distortion(g, test) for g, _ in refs]
                spread = max(ref_d) / min(ref_d) - 1.0
                best, ref_note = min(ref_d), f"best of {restarts} (spread {spread:.2%})"
            row: dict = {"d": d, "M": m, "best": best, "reference": ref_note, "methods": {}}
            row["methods"]["standard grid"] = {"D": grid_distortion(standard, test), "s": build}
            configs = {
                "clvq (default)": QuantizerConfig(n_points=m),
                "gaussian": QuantizerConfig(n_points=m, method="gaussian"),
                "gaussian, learnt": QuantizerConfig(n_points=m, method="gaussian", isotropy_tol=0),
            }
            for name, cfg in configs.items():
                dist, dist_in, secs = [], [], []
                for seed in range(seeds):
                    x = np.random.default_rng([seed, d]).standard_normal((n_runs, 1, d))
                    t1 = time.perf_counter()
                    chain = quantize_chain(x, cfg, seed=seed)
                    secs.append(time.perf_counter() - t1)
                    dist.append(grid_distortion(chain.grids[0], test))
                    dist_in.append(float(chain.distortion[0]))
                row["methods"][name] = {
                    "D": float(np.mean(dist)),
                    "D_in_sample": float(np.mean(dist_in)),
                    "s": float(np.median(secs)),
                }
            rows.append(row)
            print(f"   d = {d}, M = {m} done", flush=True)
    print_table(
        f"5. Out-of-sample distortion E|X - q(X)|^2 of N(0, I_d) grids (NR = {n_runs} samples, "
        f"{seeds} seeds; d = 1 exact closed form, else {n_test:.0e} fresh test points; best = "
        f"exact optimum (d = 1) or best of {restarts} reference runs (d >= 2); time = one "
        "quantize_chain call with N = 0 (standard grid: its one-time build))",
        ["d", "M", "method", "D (out of sample)", "D / best", "in-sample D", "time (s)"],
        [
            [
                str(r["d"]),
                str(r["M"]),
                name,
                f"{v['D']:.6g}",
                f"{v['D'] / r['best']:.4f}",
                f"{v['D_in_sample']:.6g}" if "D_in_sample" in v else "",
                f"{v['s']:.3f}",
            ]
            for r in rows
            for name, v in [("best", {"D": r["best"], "s": float("nan")}), *r["methods"].items()]
        ],
    )
    for r in rows:
        print(f"   d = {r['d']}, M = {r['M']}: best = {r['reference']}")
    return rows


# --------------------------------------------------------------------------------------------
# 6. the planner's laws (anisotropic)
# --------------------------------------------------------------------------------------------


def bench_planner_law(n_runs: int, seeds: int, m: int, n_test: int) -> list[dict]:
    model = NCVTargetModel(DT, SIGMA_EPS)
    sd0 = np.array([500.0, 2.0, 500.0, 2.0])  # table 3's spread initial law (m, m/s)
    scales = time_to_go_scales(N_STEPS, DT)
    ref_effort = gg.LearnEffort(
        clvq_samples=REFERENCE_EFFORT["clvq_per_point"] * m,
        lloyd_iters=200,
        lloyd_samples=max(REFERENCE_EFFORT["batch_per_point"] * m, REFERENCE_MIN_BATCH),
        average_last=50,
    )
    laws, refs, tests = [], [], []
    for t in range(N_STEPS + 1):
        mean, cov = model.moments(np.zeros(4), np.diag(sd0**2), t)
        cov_x = cov * np.outer(scales[t], scales[t])
        lam, vecs = np.linalg.eigh(cov_x)
        rng = np.random.default_rng([50_000, t])
        root = vecs * np.sqrt(np.clip(lam, 0, None))
        tests.append(rng.standard_normal((n_test, 4)) @ root.T)
        keep = lam > 1e-9 * lam.max()
        ref = gg.learn_gaussian_grid(np.sqrt(lam[keep]), m, ref_effort, rng) @ vecs[:, keep].T
        refs.append(fresh_distortion(ref, tests[-1]))
        laws.append(np.sqrt(np.clip(lam[::-1], 0, None)))
    methods = {
        "clvq (default)": QuantizerConfig(n_points=m),
        "gaussian": QuantizerConfig(n_points=m, method="gaussian"),
        "gaussian, fresh 2e5 / 5e4": QuantizerConfig(
            n_points=m, method="gaussian", fresh_samples=200_000, fresh_batch=50_000
        ),
        "gaussian, mapped grid": QuantizerConfig(n_points=m, method="gaussian", isotropy_tol=1e9),
    }
    rows = []
    for name, cfg in methods.items():
        ratios, secs = [], []
        for seed in range(seeds):
            w0 = np.random.default_rng(seed + 1000).standard_normal((n_runs, 4)) * sd0
            samples = simulate(model, w0, N_STEPS, seed=seed)
            t1 = time.perf_counter()
            chain = quantize_chain(
                samples, cfg, scales=scales, transition_matrix=model.transition, seed=seed
            )
            secs.append(time.perf_counter() - t1)
            ratios.append(
                [
                    fresh_distortion(chain.grids[t] * scales[t], tests[t]) / refs[t]
                    for t in range(N_STEPS + 1)
                ]
            )
        rows.append(
            {
                "method": name,
                "ratio_per_t": np.mean(ratios, axis=0).tolist(),
                "seconds": float(np.median(secs)),
            }
        )
    print_table(
        f"6. Planner's laws: out-of-sample distortion / reference per time (NCV, w_0 ~ "
        f"N(0, diag(sd {sd0.tolist()}))), time-to-go metric, N = {N_STEPS}, M = {m}, NR = "
        f"{n_runs}, {seeds} seeds, {n_test:.0e} test points of each exact law; reference = "
        "a long run on the exact law; time = one quantize_chain call (all N + 1 times)",
        ["method", *(f"t={t}" for t in range(N_STEPS + 1)), "time (s)"],
        [
            [r["method"], *(f"{v:.4f}" for v in r["ratio_per_t"]), f"{r['seconds']:.3f}"]
            for r in rows
        ],
    )
    for t, sd in enumerate(laws):
        print(f"   t = {t}: std of the law along its axes {np.round(sd, 1).tolist()}")
    return rows


# --------------------------------------------------------------------------------------------
# 7. the planner's decisions
# --------------------------------------------------------------------------------------------


def bench_planner_decisions(episodes: int, every: int, seeds: int) -> list[dict]:
    """Scenario 3, improved mode: do the two quantizers choose different first moves?

    Along ``episodes`` episodes (env seeds 0.., driven by the default improved planner), at
    every ``every``-th step a fresh planner per (method, seed) replans and decides; the
    agreement of the moves between two seeds of one method (the planner's Monte Carlo noise)
    is compared with the agreement between the methods.
    """
    import gymnasium as gym

    import bot_env  # noqa: F401  (registers the envs)
    from agents.planning.planner import PlannerConfig, QuantizedMDPPlanner

    env = gym.make("bot_env/Scenario3-v0")
    methods = {
        "clvq": QuantizerConfig(),
        "gaussian": QuantizerConfig(method="gaussian"),
    }
    moves: dict[str, list[list[int]]] = {k: [] for k in methods}
    forecasts: dict[str, list[list[float]]] = {k: [] for k in methods}
    secs: dict[str, list[float]] = {k: [] for k in methods}
    for episode in range(episodes):
        driver = QuantizedMDPPlanner(env, episode, PlannerConfig(mode="improved"))
        obs, info = env.reset(seed=episode)
        step, done = 0, False
        while not done:
            if step % every == 0:
                for name, qcfg in methods.items():
                    row_m, row_f = [], []
                    for seed in range(seeds):
                        agent = QuantizedMDPPlanner(
                            env, 100 + seed, PlannerConfig(mode="improved", quantizer=qcfg)
                        )
                        row_m.append(agent.decide(obs, info))
                        assert agent.plan is not None
                        row_f.append(agent.plan.forecast)
                        secs[name].append(agent.plan.timings["quantize"])
                    moves[name].append(row_m)
                    forecasts[name].append(row_f)
            obs, _, term, trunc, info = env.step(driver.decide(obs, info))
            step += 1
            done = term or trunc

    def agree(a: list[list[int]], b: list[list[int]], same: bool) -> float:
        hits = [
            x == y
            for ra, rb in zip(a, b, strict=True)
            for i, x in enumerate(ra)
            for j, y in enumerate(rb)
            if not same or i < j
        ]
        return float(np.mean(hits))

    rows = [
        {
            "pair": "clvq seed vs clvq seed",
            "agreement": agree(moves["clvq"], moves["clvq"], True),
        },
        {
            "pair": "gaussian seed vs gaussian seed",
            "agreement": agree(moves["gaussian"], moves["gaussian"], True),
        },
        {
            "pair": "clvq seed vs gaussian seed",
            "agreement": agree(moves["clvq"], moves["gaussian"], False),
        },
    ]
    for name in methods:
        f = np.array(forecasts[name])
        rows.append(
            {
                "pair": f"{name}: forecast (dB/step) mean, seed sd; quantize s",
                "forecast_mean": float(f.mean()),
                "forecast_seed_sd": float(f.std(axis=1, ddof=1).mean()),
                "quantize_s": float(np.median(secs[name])),
            }
        )
    diff = np.array(forecasts["gaussian"]).mean(axis=1) - np.array(forecasts["clvq"]).mean(axis=1)
    print_table(
        f"7. Scenario 3, improved mode: first moves at {len(moves['clvq'])} states (every "
        f"{every} steps of {episodes} episodes), {seeds} planner seeds per method; forecast "
        "difference "
        f"gaussian - clvq {diff.mean():+.3f} +- {1.96 * diff.std(ddof=1) / np.sqrt(diff.size):.3f}"
        " dB/step",
        ["pair", "move agreement", "forecast", "seed sd", "quantize (s)"],
        [
            [
                r["pair"],
                f"{r['agreement']:.2f}" if "agreement" in r else "",
                f"{r['forecast_mean']:.3f}" if "forecast_mean" in r else "",
                f"{r['forecast_seed_sd']:.3f}" if "forecast_seed_sd" in r else "",
                f"{r['quantize_s']:.3f}" if "quantize_s" in r else "",
            ]
            for r in rows
        ],
    )
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, help="write the rows to this JSON file")
    parser.add_argument(
        "--part",
        action="append",
        choices=PARTS,
        help="tables to run (repeatable; default: metric clvq chaining time)",
    )
    parser.add_argument("--runs", type=int, default=20_000, help="NR for tables 1-3, 5, 6")
    parser.add_argument("--seeds", type=int, default=3, help="seeds averaged in tables 1-3, 5, 6")
    parser.add_argument("--repeats", type=int, default=3, help="timing repeats in table 4")
    parser.add_argument("--dims", default="1,2,4,8", help="table 5: dimensions")
    parser.add_argument("--sizes", default="50,100,200,500", help="table 5: grid sizes M")
    parser.add_argument("--restarts", type=int, default=3, help="table 5: reference runs")
    parser.add_argument("--test", type=int, default=1_000_000, help="tables 5-6: test points")
    args = parser.parse_args(argv)
    parts = args.part or ["metric", "clvq", "chaining", "time"]
    start = time.perf_counter()
    compile_info = measure_compile()
    out: dict = {"compile": compile_info}
    if "metric" in parts:
        out["metric"] = bench_metric(args.runs, args.seeds)
    if "clvq" in parts:
        out["clvq"] = bench_clvq(args.runs, args.seeds, ref_runs=200_000)
    if "chaining" in parts:
        out["chaining"] = bench_chaining(args.runs, args.seeds)
    if "time" in parts:
        out["time"] = bench_time(args.repeats, compile_info)
    if "optimality" in parts:
        out["optimality"] = bench_optimality(
            [int(v) for v in args.dims.split(",")],
            [int(v) for v in args.sizes.split(",")],
            args.runs,
            args.seeds,
            args.restarts,
            args.test,
        )
    if "planner_law" in parts:
        out["planner_law"] = bench_planner_law(args.runs, args.seeds, 100, args.test)
    if "planner_decisions" in parts:
        out["planner_decisions"] = bench_planner_decisions(3, 3, args.seeds)
    print(f"\ntotal {time.perf_counter() - start:.0f} s")
    write_json(args.json, out)
    return 0


PARTS = ("metric", "clvq", "chaining", "time", "optimality", "planner_law", "planner_decisions")


if __name__ == "__main__":
    raise SystemExit(main())
