"""Quality and cost of the target-chain quantizer (:mod:`agents.planning.quantization`).

    python benchmarks/quantization.py                  # all four tables
    python benchmarks/quantization.py --json out.json  # also write the rows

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

Values are means over a few seeds; everything is seeded.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
from common import write_json  # benchmarks/common.py: {"meta", "rows"} JSON
from scipy.special import i0e, i1e

from agents.planning import quantization as q
from agents.planning.quantization import (
    QuantizerConfig,
    quantize_chain,
    time_to_go_scales,
    whitened_scales,
)
from bot_env.models.targets import NCVTargetModel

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


def print_table(title: str, header: list[str], rows: list[list[str]]) -> None:
    widths = [max(len(h), *(len(r[k]) for r in rows)) for k, h in enumerate(header)]
    print(f"\n{title}")
    print("  ".join(h.rjust(w) for h, w in zip(header, widths, strict=True)))
    for r in rows:
        print("  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)))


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
    return float(q._assign(test, np.ascontiguousarray(points.T), idx).mean())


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
    hits = sum(sum(k.stats.cache_hits.values()) for k in (q._assign, q._clvq_pass, q._lloyd))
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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, help="write the rows to this JSON file")
    parser.add_argument("--runs", type=int, default=20_000, help="NR for tables 1-3")
    parser.add_argument("--seeds", type=int, default=3, help="seeds averaged in tables 1-3")
    parser.add_argument("--repeats", type=int, default=3, help="timing repeats in table 4")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    compile_info = measure_compile()
    out = {
        "metric": bench_metric(args.runs, args.seeds),
        "clvq": bench_clvq(args.runs, args.seeds, ref_runs=200_000),
        "chaining": bench_chaining(args.runs, args.seeds),
        "time": bench_time(args.repeats, compile_info),
        "compile": compile_info,
    }
    print(f"\ntotal {time.perf_counter() - start:.0f} s")
    write_json(args.json, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
