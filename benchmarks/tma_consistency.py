"""Consistency (NEES) and efficiency (RMSE / sqrt(PCRLB)) of the TMA filter in scenarios 3-4.

    python benchmarks/tma_consistency.py                        # 200 episodes per cell
    python benchmarks/tma_consistency.py --episodes 50 --kernels numba
    python benchmarks/tma_consistency.py --json out/bench_tma_consistency.json
    python benchmarks/tma_consistency.py --part alarms --episodes 2000 --kernels numba

Part ``nees`` (the default). For each scenario, agent and kernel, episodes with seeds
``seed_start ..`` (2000-2199 by default: never 5000-5099, the comparison's seeds) run in
``BOTEnv`` with ``tma.kernel`` set; the agents are ``none`` (the zero move, or the nearest
feasible one) and ``random`` (a uniform feasible move, ``np.random.default_rng(10000 + seed)``).
From each episode's record:

* the NEES ``e^T P^-1 e`` of the 4-D kinematic state (x, vx, y, vy), ``e`` the estimate minus
  the truth, ``P`` the filter's covariance of it; averaged over the controlled phase (times
  reached by a controlled step) and per time step, with the two-sided 95% chi-square bounds
  ``chi2.ppf([0.025, 0.975], 4 n) / n`` for ``n`` independent samples, and, for the phase
  average, an episode-level interval (mean of the per-episode averages +- 1.96 standard
  errors: the samples of one episode are correlated, so the chi-square bounds are too narrow);
* the PCRLB of the 5-D state along the episode's true trajectory
  (:func:`bot_env.tma.pcrlb.tma_pcrlb`): the true process (the target's ``sigma_eps``, a
  constant rest frequency), the measurement Jacobian at the true state and the carrier's
  position and velocity, the detection probability of each step (0 or 1 with the scenario's
  deterministic detection), the filter's initial covariance as the prior information; then
  the position RMSE over episodes and ``sqrt`` of the episodes' mean position bound (trace of
  the (x, y) block), and their ratio, the filter's efficiency (1 is the bound);
* where the NEES comes from, per step (``--per-step``): the error and covariance rotated to the
  line of sight from the carrier to the target, the normalised squared errors ``e_i^2 / P_ii``
  of the position along and across it and of the velocity along and across it (each 1 for a
  consistent filter), and the mean signed along-line error ``e_along / sqrt(P_along)`` (0 for
  an unbiased one; positive: the estimate too far);
* the controlled-phase NEES of consecutive blocks of 200 episodes (when there are two or more):
  how far the 200-episode figure moves from one set of seeds to the next.

The prior velocity is the scenario's ``tma.prior_velocity`` (scenarios 3-4: ``auto``, the
target law's); ``--tma '{"prior_velocity": "zero"}'`` runs the filter with the former
0 +- ``prior_speed_std_mps`` per axis for a before/after comparison (any ``tma`` key may be
overridden that way).

Part ``alarms``: the divergence detector of the tracker (``tma.nis_window``). Each episode
runs twice, with the detector and without it (``nis_window: 0``); neither agent looks at the
estimate, so both runs see the same carrier path and measurements. A re-initialisation is
*justified* when the filter without the detector is inconsistent at or after the time the
detector fired (its 4-D NEES exceeds ``chi2.ppf(0.999, 4) = 18.5`` then); otherwise it is a
*false alarm*. An episode has *diverged* when its final 4-D NEES exceeds 100 (the filter's
covariance understates its error by a factor of about 5 in standard deviation: the issue's
reproducer reached 10^4); the table counts those with and without the detector, how many of
the latter the detector caught (fired in), and, apart, the episodes whose final position error
exceeds 5 km (a poorly observable geometry may do that with an honest covariance).

Prints tables; ``--json`` writes ``{"meta", "rows"}`` (benchmarks/common.py).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from collections.abc import Iterable
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np
from common import write_json  # benchmarks/common.py: {"meta", "rows"} JSON

AGENTS = ("none", "random")
KERNELS = ("filterpy", "numba")
SCENARIOS = ("scenario3", "scenario4")
#: seeds of the comparison (docs/results.md): not to be used here
RESERVED_SEEDS = range(5000, 5100)
#: episodes per block of the block NEES
BLOCK = 200
#: keys of the line-of-sight parts of the NEES (:func:`line_of_sight_parts`)
PART_NAMES = ("pos_along", "pos_across", "vel_along", "vel_across", "z_along")

_ENVS: dict[tuple[str, str, str], Any] = {}


def _env(scenario: str, kernel: str, tma: dict[str, Any]) -> Any:
    """One BOTEnv per (scenario, kernel, tma overrides) and process."""
    from bot_env.envs.bot_env import BOTEnv

    key = (scenario, kernel, json.dumps(tma, sort_keys=True))
    if key not in _ENVS:
        _ENVS[key] = BOTEnv(scenario, tma={**tma, "kernel": kernel})
    return _ENVS[key]


def play(env: Any, agent: str, seed: int) -> tuple[Any, list[dict[str, Any]]]:
    """One episode; returns its record and the infos of every decision (reset included)."""
    _, info = env.reset(seed=seed)
    infos = [info]
    rng = np.random.default_rng(10_000 + seed)
    zero = env.lattice.zero_action
    done = False
    while not done:
        mask = info["action_mask"]
        if agent == "none":
            action = env.lattice.nearest_feasible(zero, mask)
        else:
            action = int(rng.choice(np.flatnonzero(mask)))
        _, _, done, _, info = env.step(action)
        infos.append(info)
    return env.privileged().episode_record(), infos


def episode_statistics(env: Any, record: Any) -> dict[str, np.ndarray]:
    """Per-time NEES, squared position error and position PCRLB of one single-target record.

    Returns arrays of shape (T,) (NaN before the track starts): ``nees`` (4-D), ``err2``
    (m^2), ``bound`` (trace of the PCRLB's position block, m^2), and ``controlled`` (bool);
    and ``parts``, shape (T, 5): the NEES's line-of-sight parts (:func:`line_of_sight_parts`).
    """
    from bot_env.tma.model import measurement_covariance, process_model
    from bot_env.tma.pcrlb import tma_pcrlb

    sc = env.scenario
    target = sc.targets[0]
    times = record.n_times
    nees = np.full(times, np.nan)
    err2 = np.full(times, np.nan)
    bound = np.full(times, np.nan)
    parts = np.full((times, 5), np.nan)
    mean, cov, truth = record.tma_mean[:, 0], record.tma_cov[:, 0], record.targets[:, 0]
    started = np.isfinite(mean).all(axis=1)
    out = {"nees": nees, "err2": err2, "bound": bound, "parts": parts}
    if not started.any():
        return {**out, "controlled": record.controlled}
    t0 = int(np.argmax(started))
    for t in range(t0, times):
        e = mean[t, :4] - truth[t]
        nees[t] = float(e @ np.linalg.solve(cov[t, :4, :4], e))
        err2[t] = e[0] ** 2 + e[2] ** 2
        parts[t] = line_of_sight_parts(e, cov[t, :4, :4], truth[t], record.carrier[t, :2])
    # the bound: the true process, measurements at the true state, the filter's prior
    cfg = dataclasses.replace(sc.tma, sigma_eps=target.model.sigma_eps, f0_drift_std_hz=0.0)
    transition, q = process_model(cfg, sc.time_step)
    r = measurement_covariance(cfg)
    dt = sc.time_step
    carrier_v = np.empty((times, 2))
    carrier_v[0] = env.mission.nominal[0, :2] / dt
    carrier_v[1:] = np.diff(record.carrier[:, :2], axis=0) / dt
    carrier = np.column_stack([record.carrier[:, :2], carrier_v])
    truth5 = np.column_stack([truth, np.full(times, target.tonal_frequency)])
    se = env.sensor.signal_excess(record.cw)[:, 0]
    pd = np.asarray(sc.sonar.equation.detection_probability(se), dtype=float)
    if not sc.sonar.require_detection:
        pd = np.ones(times)
    b = tma_pcrlb(truth5[t0:], carrier[t0:], cov[t0], pd[t0:], transition, q, r, cfg.sound_speed)
    bound[t0:] = b[:, 0, 0] + b[:, 2, 2]
    return {**out, "controlled": record.controlled}


def line_of_sight_parts(
    e: np.ndarray, cov: np.ndarray, truth: np.ndarray, carrier_xy: np.ndarray
) -> np.ndarray:
    """Where one NEES comes from: the error in the line-of-sight frame.

    Parameters
    ----------
    e : np.ndarray, shape (4,)
        Estimate minus truth of (x, vx, y, vy) (m, m/s).
    cov : np.ndarray, shape (4, 4)
        The filter's covariance of it.
    truth : np.ndarray, shape (4,)
        The true state; the line of sight is from ``carrier_xy`` (m, shape (2,)) to it.

    Returns
    -------
    np.ndarray, shape (5,)
        ``e_i^2 / P_ii`` (dimensionless) of the position along and across the line of sight
        and of the velocity along and across it, then the signed ``e_along / sqrt(P_along)``
        of the position (positive: the estimate beyond the target).
    """
    d = truth[[0, 2]] - carrier_xy
    u = d / max(math.hypot(float(d[0]), float(d[1])), 1e-9)
    rot = np.zeros((4, 4))
    rot[0, [0, 2]] = u
    rot[1, [0, 2]] = (u[1], -u[0])
    rot[2, [1, 3]] = u
    rot[3, [1, 3]] = (u[1], -u[0])
    er, var = rot @ e, np.diag(rot @ cov @ rot.T)
    return np.append(er**2 / var, er[0] / math.sqrt(var[0]))


def run_nees_cell(
    scenario: str, agent: str, kernel: str, seeds: list[int], tma: dict[str, Any]
) -> dict[str, np.ndarray]:
    """Stacked per-time statistics of ``seeds`` (arrays of shape (episodes, T))."""
    env = _env(scenario, kernel, tma)
    rows: dict[str, list[np.ndarray]] = {
        "nees": [],
        "err2": [],
        "bound": [],
        "parts": [],
        "controlled": [],
    }
    for seed in seeds:
        record, _ = play(env, agent, seed)
        for key, value in episode_statistics(env, record).items():
            rows[key].append(value)
    out = {key: np.array(value) for key, value in rows.items()}
    out["seed"] = np.array(seeds)
    return out


#: NEES above which the no-detector filter counts as inconsistent (chi2.ppf(0.999, 4))
INCONSISTENT_NEES = 18.467
#: a final 4-D NEES above this: the episode diverged; a final error (m) above this: large
DIVERGED_NEES, LARGE_ERROR_M = 100.0, 5_000.0


def run_alarm_cell(
    scenario: str, agent: str, kernel: str, seeds: list[int], tma: dict[str, Any]
) -> list[dict[str, Any]]:
    """Each seed with and without the divergence detector: what it did, and whether needed."""
    env_on = _env(scenario, kernel, tma)
    env_off = _env(scenario, kernel, {**tma, "nis_window": 0})
    out = []
    for seed in seeds:
        on, _ = play(env_on, agent, seed)
        off, _ = play(env_off, agent, seed)
        s_on, s_off = episode_statistics(env_on, on), episode_statistics(env_off, off)
        fires = np.flatnonzero(on.tma_reinitialized[:, 0])
        first = int(fires[0]) if fires.size else -1
        nees_off = s_off["nees"]
        justified = first >= 0 and bool(np.nanmax(nees_off[first:]) > INCONSISTENT_NEES)
        row: dict[str, Any] = {"seed": seed, "fires": int(fires.size), "first_fire": first}
        row["justified"] = justified
        gap = on.targets[:, 0, [0, 2]] - on.carrier[:, :2]
        row["closest_approach_m"] = float(np.hypot(gap[:, 0], gap[:, 1]).min())
        for name, st in (("on", s_on), ("off", s_off)):
            err, nees = math.sqrt(float(st["err2"][-1])), float(st["nees"][-1])
            row[f"final_error_{name}_m"] = err
            row[f"final_nees_{name}"] = nees
            row[f"diverged_{name}"] = bool(nees > DIVERGED_NEES)
            row[f"large_error_{name}"] = bool(err > LARGE_ERROR_M)
        out.append(row)
    return out


def part_alarms(args: argparse.Namespace, seeds: list[int], tma: dict[str, Any]) -> list[dict]:
    """The detector's table: one row per cell, with the episodes that fired or diverged."""
    from scipy.stats import beta

    cells = list(_cells(args))
    jobs = [(cell, chunk) for cell in cells for chunk in _chunks(seeds, args.workers)]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        futures = [pool.submit(run_alarm_cell, *cell, chunk, tma) for cell, chunk in jobs]
        results = [f.result() for f in futures]
    rows = []
    for cell in cells:
        eps = [e for (c, _), res in zip(jobs, results, strict=True) if c == cell for e in res]
        n = len(eps)
        fired = [e for e in eps if e["fires"]]
        false = [e for e in fired if not e["justified"]]
        k = len(false)
        upper = float(beta.ppf(0.975, k + 1, n - k))  # Clopper-Pearson 95% upper bound
        rows.append(
            {
                "scenario": cell[0],
                "agent": cell[1],
                "kernel": cell[2],
                "episodes": n,
                "episodes_fired": len(fired),
                "reinitializations": sum(e["fires"] for e in eps),
                "justified": len(fired) - k,
                "false_alarms": k,
                "false_alarm_rate": k / n,
                "false_alarm_rate_upper95": upper,
                "diverged_without": sum(e["diverged_off"] for e in eps),
                "caught": sum(e["diverged_off"] and e["fires"] > 0 for e in eps),
                "diverged_with": sum(e["diverged_on"] for e in eps),
                "large_error_without": sum(e["large_error_off"] for e in eps),
                "large_error_with": sum(e["large_error_on"] for e in eps),
                "episodes_detail": [
                    e
                    for e in eps
                    if e["fires"] or e["diverged_off"] or e["diverged_on"] or e["large_error_off"]
                ],
            }
        )
    print(
        f"{'scenario':10s} {'agent':7s} {'kernel':9s} {'episodes':>8s} {'fired':>5s} "
        f"{'justified':>9s} {'false':>5s} {'rate 95% up':>11s} {'diverged w/o':>12s} "
        f"{'caught':>6s} {'diverged with':>13s} {'>5 km w/o':>9s} {'>5 km with':>10s}"
    )
    for r in rows:
        print(
            f"{r['scenario']:10s} {r['agent']:7s} {r['kernel']:9s} {r['episodes']:8d} "
            f"{r['episodes_fired']:5d} {r['justified']:9d} {r['false_alarms']:5d} "
            f"{r['false_alarm_rate_upper95']:11.1e} {r['diverged_without']:12d} "
            f"{r['caught']:6d} {r['diverged_with']:13d} {r['large_error_without']:9d} "
            f"{r['large_error_with']:10d}"
        )
    for r in rows:
        for e in r["episodes_detail"]:
            print(
                f"  {r['scenario']} {r['agent']} {r['kernel']} seed {e['seed']} (closest "
                f"approach {e['closest_approach_m']:.0f} m): fired "
                f"{e['fires']}x (first t={e['first_fire']}, "
                f"{'justified' if e['justified'] else 'FALSE ALARM' if e['fires'] else '-'}); "
                f"final error {e['final_error_off_m']:.0f} m (NEES "
                f"{e['final_nees_off']:.0f}) without, {e['final_error_on_m']:.0f} m (NEES "
                f"{e['final_nees_on']:.1f}) with the detector"
            )
    return rows


def chi2_bounds(n: int, dof: int = 4) -> tuple[float, float]:
    """Two-sided 95% bounds of the average of ``n`` independent chi-square(dof) values."""
    from scipy.stats import chi2

    lo, hi = chi2.ppf([0.025, 0.975], dof * n) / n
    return float(lo), float(hi)


def summarise(stats: dict[str, np.ndarray]) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """Controlled-phase summary and per-step rows of one cell's stacked statistics."""
    nees, err2, bound = stats["nees"], stats["err2"], stats["bound"]
    ctrl = stats["controlled"].astype(bool)
    sel = ctrl & np.isfinite(nees)
    n = int(sel.sum())
    lo, hi = chi2_bounds(n)
    has = sel.any(axis=1)
    per_episode = np.array([nees[i, sel[i]].mean() for i in np.flatnonzero(has)])
    half = 1.96 * per_episode.std(ddof=1) / math.sqrt(per_episode.size)
    worst = np.argsort(-per_episode)[:3]
    seeds = stats["seed"][has]
    rmse = math.sqrt(float(err2[sel].mean()))
    crlb = math.sqrt(float(bound[sel].mean()))
    phase = {
        "samples": n,
        "episodes": int(per_episode.size),
        "nees": float(nees[sel].mean()),
        "chi2_lo": lo,
        "chi2_hi": hi,
        "episode_ci_lo": float(per_episode.mean() - half),
        "episode_ci_hi": float(per_episode.mean() + half),
        "episode_median": float(np.median(per_episode)),
        "worst_episodes": [
            {"seed": int(seeds[i]), "nees": float(per_episode[i])} for i in worst.tolist()
        ],
        "inside": bool(lo <= nees[sel].mean() <= hi),
        "block_episodes": BLOCK,
        "block_nees": [
            float(per_episode[i : i + BLOCK].mean())
            for i in range(0, per_episode.size - BLOCK + 1, BLOCK)
        ],
        "rmse_m": rmse,
        "sqrt_pcrlb_m": crlb,
        "efficiency": rmse / crlb,
    }
    steps = []
    for t in range(nees.shape[1]):
        ok = np.isfinite(nees[:, t])
        m = int(ok.sum())
        if m == 0:
            continue
        lo_t, hi_t = chi2_bounds(m)
        rm = math.sqrt(float(err2[ok, t].mean()))
        cb = math.sqrt(float(bound[ok, t].mean()))
        part = stats["parts"][ok, t].mean(axis=0)
        steps.append(
            {
                "t": t,
                "controlled": bool(ctrl[0, t]),
                "episodes": m,
                "nees": float(nees[ok, t].mean()),
                "chi2_lo": lo_t,
                "chi2_hi": hi_t,
                "rmse_m": rm,
                "sqrt_pcrlb_m": cb,
                "efficiency": rm / cb,
                **{name: float(v) for name, v in zip(PART_NAMES, part, strict=True)},
            }
        )
    ctrl_parts = stats["parts"][sel].mean(axis=0)
    phase.update({name: float(v) for name, v in zip(PART_NAMES, ctrl_parts, strict=True)})
    return phase, steps


def _cells(args: argparse.Namespace) -> Iterable[tuple[str, str, str]]:
    for scenario in args.scenarios:
        for agent in args.agents:
            for kernel in args.kernels:
                yield scenario, agent, kernel


def _chunks(seeds: list[int], parts: int) -> list[list[int]]:
    size = max(1, math.ceil(len(seeds) / parts))
    return [seeds[i : i + size] for i in range(0, len(seeds), size)]


def part_nees(args: argparse.Namespace, seeds: list[int], tma: dict[str, Any]) -> list[dict]:
    """The NEES / PCRLB table: one row per cell, with its per-step rows."""
    cells = list(_cells(args))
    jobs = [(cell, chunk) for cell in cells for chunk in _chunks(seeds, args.workers)]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        futures = [pool.submit(run_nees_cell, *cell, chunk, tma) for cell, chunk in jobs]
        results = [f.result() for f in futures]
    rows = []
    for cell in cells:
        parts = [res for (c, _), res in zip(jobs, results, strict=True) if c == cell]
        stacked = {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}
        phase, steps = summarise(stacked)
        rows.append(
            {"scenario": cell[0], "agent": cell[1], "kernel": cell[2], **phase, "steps": steps}
        )
    print(
        f"{'scenario':10s} {'agent':7s} {'kernel':9s} {'samples':>7s} {'NEES':>6s} "
        f"{'chi2 95%':>13s} {'episode 95%':>13s} {'median':>6s} {'RMSE m':>7s} "
        f"{'sqrtCRLB':>8s} {'eff':>5s}  worst episodes (seed: NEES)"
    )
    for row in rows:
        print(
            f"{row['scenario']:10s} {row['agent']:7s} {row['kernel']:9s} {row['samples']:7d} "
            f"{row['nees']:6.2f} {row['chi2_lo']:6.2f}-{row['chi2_hi']:<6.2f} "
            f"{row['episode_ci_lo']:6.2f}-{row['episode_ci_hi']:<6.2f} "
            f"{row['episode_median']:6.2f} {row['rmse_m']:7.0f} {row['sqrt_pcrlb_m']:8.0f} "
            f"{row['efficiency']:5.2f}  "
            + ", ".join(f"{w['seed']}: {w['nees']:.1f}" for w in row["worst_episodes"])
        )
    for row in rows:
        shares = " ".join(f"{name} {row[name]:.3f}" for name in PART_NAMES)
        blocks = " ".join(f"{b:.2f}" for b in row["block_nees"])
        print(f"  {row['scenario']} {row['agent']} {row['kernel']}: {shares}", end="")
        print(f"; {BLOCK}-episode blocks: {blocks}" if len(row["block_nees"]) > 1 else "")
    if args.per_step:
        for row in rows:
            print(f"\nper step: {row['scenario']} {row['agent']} {row['kernel']}")
            print(
                f"{'t':>3s} {'ctrl':>4s} {'n':>4s} {'NEES':>6s} {'chi2 95%':>11s} "
                f"{'RMSE m':>7s} {'sqrtCRLB':>8s} {'eff':>5s} {'posAl':>5s} {'posAc':>5s} "
                f"{'velAl':>5s} {'velAc':>5s} {'zAl':>5s}"
            )
            for s in row["steps"]:
                print(
                    f"{s['t']:3d} {'yes' if s['controlled'] else '':>4s} {s['episodes']:4d} "
                    f"{s['nees']:6.2f} {s['chi2_lo']:5.2f}-{s['chi2_hi']:<5.2f} "
                    f"{s['rmse_m']:7.0f} {s['sqrt_pcrlb_m']:8.0f} {s['efficiency']:5.2f} "
                    + " ".join(f"{s[name]:5.2f}" for name in PART_NAMES)
                )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--part", choices=("nees", "alarms"), default="nees")
    parser.add_argument("--episodes", type=int, default=200, help="episodes per cell")
    parser.add_argument("--seed-start", type=int, default=2000, help="first episode seed")
    parser.add_argument("--scenarios", nargs="+", choices=SCENARIOS, default=list(SCENARIOS))
    parser.add_argument("--agents", nargs="+", choices=AGENTS, default=list(AGENTS))
    parser.add_argument("--kernels", nargs="+", choices=KERNELS, default=list(KERNELS))
    parser.add_argument("--workers", type=int, default=1, help="processes")
    parser.add_argument(
        "--tma", default="{}", help="JSON overrides of the tma block, e.g. '{\"nis_window\": 0}'"
    )
    parser.add_argument("--per-step", action="store_true", help="also print per-step tables")
    parser.add_argument("--json", help="write the rows to this JSON file")
    args = parser.parse_args()
    if args.episodes < 1 or args.workers < 1:
        parser.error("--episodes and --workers must be >= 1")
    seeds = list(range(args.seed_start, args.seed_start + args.episodes))
    clash = sorted(set(seeds) & set(RESERVED_SEEDS))
    if clash:
        parser.error(f"seeds {clash[0]}..{clash[-1]} are the comparison's (5000-5099)")
    tma = json.loads(args.tma)
    if not isinstance(tma, dict):
        parser.error(f"--tma: expected a JSON object, got {args.tma!r}")
    rows = part_nees(args, seeds, tma) if args.part == "nees" else part_alarms(args, seeds, tma)
    write_json(args.json, rows, part=args.part, tma_overrides=tma)


if __name__ == "__main__":
    main()
