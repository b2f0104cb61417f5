"""The quantized-MDP planner: replanning cost and decision quality.

    python benchmarks/planner.py                          # timing + quality, 20 episodes
    python benchmarks/planner.py --part timing            # replanning time only
    python benchmarks/planner.py --part quality --episodes 50 --json out.json
    python benchmarks/planner.py --part window            # window length, known state
    python benchmarks/planner.py --part replan            # replanning period, scenario 3
    python benchmarks/planner.py --part replan_known      # replanning period, scenarios 1-2
    python benchmarks/planner.py --part noise             # scenario 1 against sigma_eps
    python benchmarks/planner.py --part grid              # scenario 2 against M (and NR)
    python benchmarks/planner.py --part horizon_tma --episodes 10   # scenario 3 against H
    python benchmarks/planner.py --part defaults          # the default planner's replan and
                                  # decision times, every scenario (run on a quiet machine)
    python benchmarks/planner.py --part terminal --env bot_env/Scenario3-v0 --workers 2
                                  # the whole-mission planners: terminal value, olfc, rollout,
                                  # the best open-loop plan (tuning seeds 1000+)
    python benchmarks/planner.py --part rollout_rl --episodes 20 --workers 2
                                  # rollout over a committed RL policy against that policy
                                  # (scenarios 3-4, tuning seeds 1000+)

Timing: one replan at the first decision of seed 0, split into quantization (sampling + CLVQ
+ Lloyd + counting), stage costs and DP, against M, NR, the window H and the lattice; plus the
online decision time. Quality: mean cost per step, regret against the clairvoyant oracle and
paired differences against the baselines, for the paper mode and the improved mode, on
common seeds.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
from common import write_json  # benchmarks/common.py: {"meta", "rows"} JSON

import bot_env
from agents.experiments.evaluation import evaluate, run_episode
from agents.experiments.statistics import mean_ci
from agents.planning.planner import PlannerConfig, QuantizedMDPPlanner
from agents.planning.quantizer_config import QuantizerConfig
from agents.registry import make_agent
from bot_env.envs.decision_view import decision_view

ROOT = Path(__file__).resolve().parent.parent


def time_replan(env_id: str, config: PlannerConfig, repeats: int = 3) -> dict:
    """Best-of-``repeats`` phase times (s) of the first replan, and decision times (ms)."""
    env = gym.make(env_id)
    best = None
    for _ in range(repeats):
        obs, info = env.reset(seed=0)
        agent = QuantizedMDPPlanner(env, 0, config)
        agent.decide(obs, decision_view(info))  # replans, then decides
        t = agent.plan.timings
        if best is None or sum(t.values()) < sum(best.values()):
            best = dict(t)
    decisions = []
    for _ in range(min(4, agent.plan.window.horizon - 1)):
        obs, _, _, _, info = env.step(agent.mission.lattice.zero_action)
        view = decision_view(info)
        t0 = time.perf_counter()
        agent.act(obs, view)
        decisions.append(time.perf_counter() - t0)
    best["decision_ms"] = 1000 * float(np.median(decisions)) if decisions else float("nan")
    best["total"] = best["quantize"] + best["costs"] + best["dp"]
    return best


def timing_part(rows: list) -> None:
    print("\nReplanning time (s), first window of seed 0, best of 3; decision = online step")
    head = f"{'env':22s} {'mode':9s} {'H':>3s} {'M':>4s} {'NR':>6s} {'quantize':>9s} "
    print(head + f"{'costs':>7s} {'dp':>7s} {'total':>7s} {'decision ms':>12s}")
    cases = []
    for env_id, horizons in (("bot_env/Scenario1-v0", [40]), ("bot_env/Scenario3-v0", [3, 5, 8])):
        for h in horizons:
            for m in (25, 50, 100, 200):
                for nr in (5_000, 20_000):
                    if h != horizons[len(horizons) // 2] and (m != 100 or nr != 20_000):
                        continue  # vary H only at the default M, NR
                    for mode in ("paper", "improved"):
                        cases.append((env_id, mode, h, m, nr))
    time_replan("bot_env/Scenario3-v0", PlannerConfig(horizon=2))  # warm-up (numba)
    for env_id, mode, h, m, nr in cases:
        cfg = PlannerConfig(mode=mode, horizon=h, quantizer=QuantizerConfig(n_points=m, n_runs=nr))
        t = time_replan(env_id, cfg)
        rows.append({"part": "timing", "env": env_id, "mode": mode, "H": h, "M": m, "NR": nr, **t})
        print(
            f"{env_id:22s} {mode:9s} {h:3d} {m:4d} {nr:6d} {t['quantize']:9.3f} "
            f"{t['costs']:7.3f} {t['dp']:7.3f} {t['total']:7.3f} {t['decision_ms']:12.2f}"
        )


def defaults_part(rows: list, episodes: int, envs: list[str], first_seed: int) -> None:
    """Replanning and decision times of the default planner (``mdp``) over whole episodes.

    One process, no workers: measure on a quiet machine. The first episode of each env is a
    warm-up (numba compilation) and is not counted. Decision times include the replans (the
    default replans at every step).
    """
    print(f"\nDefault planner (mdp), {episodes} episodes from seed {first_seed}; times in s")
    print(
        f"{'env':22s} {'replans':>7s} {'replan p50':>10s} {'p95':>7s} {'max':>7s} "
        f"{'decision p50':>12s} {'p95':>7s} {'s/episode':>9s}"
    )
    for env_id in envs:
        env = gym.make(env_id)
        run_episode(env, make_agent("mdp", env, first_seed - 1), first_seed - 1, env_id)
        rep, dec, totals = [], [], []
        for seed in range(first_seed, first_seed + episodes):
            agent = make_agent("mdp", env, seed)
            run_episode(env, agent, seed, env_id)
            rep += agent.replan_times
            dec += agent.decision_times
            totals.append(sum(agent.decision_times))
        r, d = np.array(rep), np.array(dec)
        row = {
            "part": "defaults",
            "env": env_id,
            "episodes": episodes,
            "first_seed": first_seed,
            "replans": int(r.size),
            "replan_p50_s": float(np.median(r)),
            "replan_p95_s": float(np.percentile(r, 95)),
            "replan_max_s": float(r.max()),
            "decision_p50_s": float(np.median(d)),
            "decision_p95_s": float(np.percentile(d, 95)),
            "decision_s_per_episode": float(np.mean(totals)),
        }
        rows.append(row)
        print(
            f"{env_id:22s} {r.size:7d} {row['replan_p50_s']:10.3f} {row['replan_p95_s']:7.3f} "
            f"{row['replan_max_s']:7.3f} {row['decision_p50_s']:12.3f} "
            f"{row['decision_p95_s']:7.3f} {row['decision_s_per_episode']:9.2f}",
            flush=True,
        )


def quality_part(rows: list, episodes: int, envs: list[str]) -> None:
    print(f"\nDecision quality: mean cost per step (dB), {episodes} common seeds, 95% CI")
    baselines = ["oracle", "no_control", "random", "greedy", "best_fixed_depth", "ce_mpc"]
    for env_id in envs:
        results = evaluate(env_id, baselines, episodes, seed=0, progress=False)
        by_agent = {}
        for r in results:
            by_agent.setdefault(r.agent, []).append(r.mean_cost)
        env = gym.make(env_id)
        variants = {}
        for mode in ("paper", "improved"):
            for m in (25, 100):
                cfg = PlannerConfig(mode=mode, quantizer=QuantizerConfig(n_points=m))
                name = f"mdp_{mode}_M{m}"
                costs, forecasts = [], []
                for seed in range(episodes):
                    res = run_episode(env, QuantizedMDPPlanner(env, seed, cfg), seed, env_id)
                    costs.append(res.mean_cost)
                    forecasts.append(res.forecast_cost)
                variants[name] = (costs, forecasts)
        oracle = np.array(by_agent["oracle"])
        print(f"\n{env_id}")
        print(
            f"{'agent':22s} {'cost':>16s} {'regret vs oracle':>18s} {'mdp_improved_M100 - x':>24s}"
        )
        best = np.array(variants["mdp_improved_M100"][0])
        table = {**{k: (v, None) for k, v in by_agent.items()}, **variants}
        for name, (costs, forecasts) in table.items():
            costs = np.array(costs)
            c, c_ci = mean_ci(costs)
            g, g_ci = mean_ci(costs - oracle)
            d, d_ci = mean_ci(best - costs)
            row = {
                "part": "quality",
                "env": env_id,
                "agent": name,
                "episodes": episodes,
                "cost": c,
                "cost_ci": c_ci,
                "regret": g,
                "regret_ci": g_ci,
                "improved_minus_agent": d,
                "improved_minus_agent_ci": d_ci,
            }
            if forecasts is not None:
                row["forecast_first_window"] = float(np.nanmean(forecasts))
            rows.append(row)
            print(
                f"{name:22s} {c:8.3f} ± {c_ci:5.3f} {g:9.3f} ± {g_ci:5.3f} {d:14.3f} ± {d_ci:5.3f}"
            )


def oracle_costs(env, episodes: int, first_seed: int = 0) -> np.ndarray:
    """The clairvoyant oracle's mean cost per step (dB) on seeds ``first_seed``,
    ``first_seed + 1``, ... (``episodes`` of them), shape (episodes,)."""
    seeds = range(first_seed, first_seed + episodes)
    return np.array([run_episode(env, make_agent("oracle", env, s), s).mean_cost for s in seeds])


def window_part(rows: list, episodes: int) -> None:
    """Regret of the improved mode against its window length when the state is known."""
    print(f"\nImproved mode, known state: regret vs oracle (dB/step) by window H, {episodes} seeds")
    for env_id in ("bot_env/Scenario1-v0", "bot_env/Scenario2-v0"):
        env = gym.make(env_id)
        oracle = oracle_costs(env, episodes)
        for h in (10, 15, 20, 30, 40):
            cfg = PlannerConfig(horizon=h)
            cost = np.array(
                [
                    run_episode(env, QuantizedMDPPlanner(env, s, cfg), s).mean_cost
                    for s in range(episodes)
                ]
            )
            g, g_ci = mean_ci(cost - oracle)
            rows.append({"part": "window", "env": env_id, "H": h, "regret": g, "regret_ci": g_ci})
            print(f"{env_id:22s} H={h:3d} regret {g:6.3f} ± {g_ci:5.3f}", flush=True)


def replan_part(rows: list, episodes: int) -> None:
    """Scenario 3: replanning every step (receding horizon) against the paper's 5-step windows,
    paired against CE-MPC and greedy."""
    env_id = "bot_env/Scenario3-v0"
    env = gym.make(env_id)
    refs = {
        name: np.array(
            [run_episode(env, make_agent(name, env, s), s).mean_cost for s in range(episodes)]
        )
        for name in ("ce_mpc", "greedy")
    }
    print(
        f"\n{env_id}: improved planner, window H and replanning period; paired "
        f"differences (dB/step), {episodes} seeds"
    )
    for label, cfg in (
        ("H=5, every 5 (paper)", PlannerConfig(replan_every=5)),
        ("H=5, every step (default)", PlannerConfig()),
        ("H=5, every 2", PlannerConfig(replan_every=2)),
        ("H=3, every step", PlannerConfig(horizon=3, replan_every=1)),
    ):
        cost = np.array(
            [
                run_episode(env, QuantizedMDPPlanner(env, s, cfg), s).mean_cost
                for s in range(episodes)
            ]
        )
        out = {"part": "replan", "env": env_id, "variant": label}
        text = []
        for name, ref in refs.items():
            d, d_ci = mean_ci(cost - ref)
            out[f"minus_{name}"], out[f"minus_{name}_ci"] = d, d_ci
            text.append(f"minus {name} {d:+.3f} ± {d_ci:.3f}")
        rows.append(out)
        print(f"{label:24s} " + "   ".join(text), flush=True)


def replan_known_part(rows: list, episodes: int) -> None:
    """Scenarios 1-2 (known state): the improved mode's 20-step windows replanned only when
    used up, every 10 steps, or every 5 (the default), and more Monte Carlo draws in the
    lookahead and the cell averages; paired against the first."""
    print(f"\nImproved mode, known state: replanning period, regret vs oracle, {episodes} seeds")
    for env_id in ("bot_env/Scenario1-v0", "bot_env/Scenario2-v0"):
        env = gym.make(env_id)
        variants = {
            "every 20 (window end)": PlannerConfig(replan_every=20),
            "every 10": PlannerConfig(replan_every=10),
            "every 5 (default)": PlannerConfig(),
            "every 20, 4x samples": PlannerConfig(
                replan_every=20, lookahead_samples=1024, cell_samples=64
            ),
        }
        seeds = range(episodes)
        oracle = oracle_costs(env, episodes)
        base = None
        for name, cfg in variants.items():
            t0 = time.perf_counter()
            cost = np.array(
                [run_episode(env, QuantizedMDPPlanner(env, s, cfg), s).mean_cost for s in seeds]
            )
            wall = time.perf_counter() - t0
            g, g_ci = mean_ci(cost - oracle)
            base = cost if base is None else base
            d, d_ci = mean_ci(cost - base)
            rows.append(
                {
                    "part": "replan_known",
                    "env": env_id,
                    "agent": name,
                    "regret": g,
                    "regret_ci": g_ci,
                    "minus_every_20": d,
                    "minus_every_20_ci": d_ci,
                    "wall_s": wall,
                }
            )
            print(
                f"{env_id:22s} {name:24s} regret {g:6.3f} ± {g_ci:5.3f}   minus every 20 "
                f"{d:+.3f} ± {d_ci:.3f}   ({wall:.0f} s for {episodes} episodes)",
                flush=True,
            )


def horizon_tma_part(rows: list, episodes: int) -> None:
    """Scenario 3 (TMA): does a longer receding window find what the learned policies found?

    PPO and MaskablePPO beat the planner here by diving to the 600 m floor, 8 steps away from
    the start (docs/results.md); the default 5-step window cannot see that far. The improved
    mode with H = 5, 8 and 10 (re-planned every step), paired against H = 5 and against the
    committed MaskablePPO models of ``models/manifest.json`` (mean over their training seeds,
    as in ``bot compare``). Episodes use the comparison's seeds (``configs/experiments/
    paper.yaml``: 5000, 5001, ...), disjoint from the models' training and evaluation seeds.
    """
    from agents.experiments.experiment import load_experiment
    from agents.experiments.manifest import rl_specs

    env_id = "bot_env/Scenario3-v0"
    env = gym.make(env_id)
    first = load_experiment("paper").seed
    seeds = range(first, first + episodes)
    oracle = oracle_costs(env, episodes, first)
    models = rl_specs(ROOT / "models", ["maskable_ppo"], env_id)["maskable_ppo"]
    masked = np.mean(
        [
            [run_episode(env, make_agent(m["spec"], env, s), s).mean_cost for s in seeds]
            for m in models
        ],
        axis=0,
    )
    label = {"part": "horizon_tma", "env": env_id, "episodes": episodes, "first_seed": first}
    print(
        f"\n{env_id}: improved planner against its window H (re-planned every step), seeds "
        f"{first}-{first + episodes - 1}; MaskablePPO = mean of {len(models)} committed models"
    )
    g, g_ci = mean_ci(masked - oracle)
    rows.append({**label, "agent": "maskable_ppo", "regret": g, "regret_ci": g_ci})
    print(f"maskable_ppo regret {g:6.3f} ± {g_ci:5.3f}")
    base = None
    for h in (5, 8, 10):
        cfg = PlannerConfig(horizon=h, replan_every=1)
        results = [run_episode(env, QuantizedMDPPlanner(env, s, cfg), s) for s in seeds]
        cost = np.array([r.mean_cost for r in results])
        replan = float(np.median([r.replan_p50_s for r in results]))
        base = cost if base is None else base
        out = {**label, "agent": f"mdp_H{h}", "H": h, "replan_p50_s": replan}
        out["regret"], out["regret_ci"] = mean_ci(cost - oracle)
        out["minus_H5"], out["minus_H5_ci"] = mean_ci(cost - base)
        out["minus_maskable_ppo"], out["minus_maskable_ppo_ci"] = mean_ci(cost - masked)
        rows.append(out)
        print(
            f"H={h:2d} (replan p50 {replan:.2f} s)  regret {out['regret']:6.3f} ± "
            f"{out['regret_ci']:5.3f}   minus H=5 {out['minus_H5']:+.3f} ± "
            f"{out['minus_H5_ci']:.3f}   minus maskable_ppo {out['minus_maskable_ppo']:+.3f} ± "
            f"{out['minus_maskable_ppo_ci']:.3f}",
            flush=True,
        )


def _regret_rows(env, env_id: str, episodes: int, variants: dict, label: dict) -> list[dict]:
    """Paired regret against the oracle of each named agent factory on seeds 0..episodes-1."""
    oracle = oracle_costs(env, episodes)
    rows = []
    for name, factory in variants.items():
        cost = np.array([run_episode(env, factory(env, s), s).mean_cost for s in range(episodes)])
        g, g_ci = mean_ci(cost - oracle)
        rows.append({**label, "env": env_id, "agent": name, "regret": g, "regret_ci": g_ci})
        text = " ".join(f"{k}={v}" for k, v in label.items())
        print(f"{env_id:22s} {text:18s} {name:22s} regret {g:6.3f} ± {g_ci:5.3f}", flush=True)
    return rows


def _planner(mode: str, m: int = 100, nr: int = 20_000):
    cfg = PlannerConfig(mode=mode, quantizer=QuantizerConfig(n_points=m, n_runs=nr))
    return lambda env, seed: QuantizedMDPPlanner(env, seed, cfg)


def noise_part(rows: list, episodes: int) -> None:
    """Scenario 1 with the target's acceleration noise sigma_eps varied: how the paper mode's
    snapping error and the improved mode's regret grow with the uncertainty of the future."""
    from bot_env.scenario import read_scenario_dict

    env_id = "bot_env/Scenario1-v0"
    print(f"\n{env_id}: regret vs oracle (dB/step) against sigma_eps, {episodes} seeds")
    targets = read_scenario_dict("scenario1")["targets"]
    for sigma in (0.001, 0.002, 0.003, 0.006, 0.01):
        env = gym.make(env_id, targets=[{**t, "sigma_eps": sigma} for t in targets])
        variants = {
            "ce_mpc": lambda env, s: make_agent("ce_mpc", env, s),
            "mdp_paper_M100": _planner("paper"),
            "mdp_paper_M400": _planner("paper", 400),
            "mdp_improved_M100": _planner("improved"),
        }
        rows += _regret_rows(env, env_id, episodes, variants, {"part": "noise", "sigma": sigma})


def grid_part(rows: list, episodes: int) -> None:
    """Scenario 2 (joint 8-D chain of two targets): regret against the grid size M and NR."""
    env_id = "bot_env/Scenario2-v0"
    print(f"\n{env_id}: regret vs oracle (dB/step) against M and NR, {episodes} seeds")
    env = gym.make(env_id)
    variants = {}
    for mode, m, nr in (
        ("improved", 100, 20_000),
        ("improved", 200, 20_000),
        ("improved", 200, 50_000),
        ("improved", 400, 50_000),
        ("paper", 400, 50_000),
    ):
        variants[f"mdp_{mode}_M{m}_NR{nr // 1000}k"] = _planner(mode, m, nr)
    rows += _regret_rows(env, env_id, episodes, variants, {"part": "grid"})


#: the whole-mission variants of the ``terminal`` part (agent specs of agents.registry)
TERMINAL_VARIANTS: dict[str, object] = {
    "oracle": "oracle",
    "open_loop": "open_loop",
    "best_fixed_depth": "best_fixed_depth",
    "ce_mpc": "ce_mpc",
    "mdp_paper": "mdp_paper",
    "mdp_window": "mdp_window",
    "mdp_terminal": "mdp_terminal",
    "mdp_qmdp": {"name": "mdp", "mode": "improved", "terminal": "qmdp", "terminal_samples": 16},
    "mdp (olfc)": "mdp",
    "mdp_olfc64": {"name": "mdp", "terminal_samples": 64},
    "mdp_info": {"name": "mdp", "info_weight": 2.0},
    "rollout(bfd)": {"name": "rollout", "base": "best_fixed_depth"},
    "rollout(ce)": {"name": "rollout", "base": "ce"},
}


def _tail(costs: np.ndarray) -> tuple[float, float]:
    """p95 and maximum of per-episode values."""
    return float(np.percentile(costs, 95)), float(np.max(costs))


def terminal_part(
    rows: list,
    episodes: int,
    envs: list[str],
    first_seed: int,
    workers: int,
    variants: dict[str, object] | None = None,
) -> None:
    """The planners that see the whole mission, on common tuning seeds (issue 11).

    For each env: mean cost, regret against the oracle, the paired difference against the
    best open-loop plan (the value of feedback when negative), the tail (p95 and worst
    episode of the per-episode regret) and the replanning time, for the variants of
    ``TERMINAL_VARIANTS``. Seeds ``first_seed ..`` (default 1000: disjoint from the RL
    training seeds 0-15 and from the comparison's 5000-5099).
    """
    variants = TERMINAL_VARIANTS if variants is None else variants
    from agents.experiments.evaluation import run_evaluation

    for env_id in envs:
        pairs = {env_id: list(variants.items())}
        results = run_evaluation(pairs, episodes, first_seed, workers=workers, progress=False)
        by_agent: dict[str, list] = {}
        for r in results.results:
            by_agent.setdefault(r.agent, []).append(r)
        cost = {a: np.array([r.mean_cost for r in rs]) for a, rs in by_agent.items()}
        oracle, ol = cost["oracle"], cost.get("open_loop")
        print(f"\n{env_id}: {episodes} seeds from {first_seed}; regret vs oracle, dB/step")
        print(
            f"{'agent':18s} {'cost':>14s} {'regret':>14s} {'vs open loop':>15s} "
            f"{'p95 regret':>10s} {'worst':>7s} {'replan p50 s':>12s}"
        )
        for name in variants:
            c = cost[name]
            g, g_ci = mean_ci(c - oracle)
            d, d_ci = mean_ci(c - ol) if ol is not None and name != "open_loop" else (np.nan,) * 2
            p95, worst = _tail(c - oracle)
            rep = [r.replan_p50_s for r in by_agent[name] if np.isfinite(r.replan_p50_s)]
            rep50 = float(np.median(rep)) if rep else float("nan")
            rows.append(
                {
                    **_agent_row("terminal", env_id, name, variants[name], first_seed, c, oracle),
                    "vs_open_loop": d,
                    "vs_open_loop_ci": d_ci,
                    "regret_p95": p95,
                    "regret_worst": worst,
                    "cost_p95": float(np.percentile(c, 95)),
                    "cost_worst": float(c.max()),
                    "replan_p50_s": rep50,
                }
            )
            print(
                f"{name:18s} {c.mean():14.3f} {g:7.3f} ± {g_ci:4.2f} {d:8.3f} ± {d_ci:4.2f} "
                f"{p95:10.2f} {worst:7.2f} {rep50:12.3f}",
                flush=True,
            )


def rl_model(env_id: str, algo: str = "maskable_ppo", seed: int = 0) -> str:
    """The committed model ``ALGO:models/<algo>/<env>/<seed>.zip`` of ``env_id``."""
    return f"{algo}:{ROOT / 'models' / algo / env_id.replace('/', '_') / f'{seed}.zip'}"


def rollout_rl_part(
    rows: list,
    episodes: int,
    envs: list[str],
    first_seed: int,
    workers: int,
    n_samples: tuple[int, ...] = (16, 32),
    algo: str = "maskable_ppo",
    block: int = 2,
) -> None:
    """Rollout over a committed RL policy against that policy alone (issue 11).

    For each env: the model ``models/<algo>/<env>/0.zip``, rollout over it with S sampled
    futures (``{"name": "rollout", "base": ALGO:PATH, "n_samples": S}``) and with a margin of
    two standard errors (``margin: 2``, about the largest of 44 t statistics under no
    difference), and the oracle, on common tuning seeds ``first_seed ..``. Reported: regret
    against the oracle, the paired difference rollout - base (negative: rollout improves its
    base) with its 95% CI, the seeds where it is better / worse, and the decision time per
    step (the median over the episodes of their p50 and p95). The seeds run in blocks of
    ``block``, every variant on each block, and the table so far is printed after each block
    (a run stopped early has a complete table of its first seeds).
    """
    from agents.experiments.evaluation import run_evaluation

    for env_id in envs:
        base = rl_model(env_id, algo)
        variants: dict[str, object] = {"oracle": "oracle", algo: base}
        for s in n_samples:
            variants[f"rollout({algo}) S={s}"] = {"name": "rollout", "base": base, "n_samples": s}
        s_max = max(n_samples)
        variants[f"rollout({algo}) S={s_max} margin=2"] = {
            "name": "rollout",
            "base": base,
            "n_samples": s_max,
            "margin": 2.0,
        }
        pairs = {env_id: list(variants.items())}
        by_agent: dict[str, list] = {}
        table: list[dict] = []
        for b0 in range(0, episodes, block):
            n = min(block, episodes - b0)
            results = run_evaluation(
                pairs, n, first_seed + b0, workers=min(workers, n), progress=False
            )
            for r in results.results:
                by_agent.setdefault(r.agent, []).append(r)
            table = _rollout_rl_table(env_id, base, algo, variants, by_agent, first_seed)
        rows += table


def _agent_row(
    part: str,
    env_id: str,
    name: str,
    spec: object,
    first_seed: int,
    c: np.ndarray,
    oracle: np.ndarray,
) -> dict:
    """The head of one agent's JSON row: where it ran, its mean cost and its regret (dB/step).

    ``c`` and ``oracle``: the agent's and the oracle's per-episode costs, shape (episodes,).
    """
    g, g_ci = mean_ci(c - oracle)
    return {
        "part": part,
        "env": env_id,
        "agent": name,
        "spec": spec,
        "episodes": int(c.size),
        "first_seed": first_seed,
        "cost": float(c.mean()),
        "regret": g,
        "regret_ci": g_ci,
    }


def _rollout_rl_table(
    env_id: str,
    base: str,
    algo: str,
    variants: dict[str, object],
    by_agent: dict[str, list],
    first_seed: int,
) -> list[dict]:
    """Print the ``rollout_rl`` table of the episodes so far; its rows."""
    for rs in by_agent.values():
        rs.sort(key=lambda r: r.seed)
    cost = {a: np.array([r.mean_cost for r in rs]) for a, rs in by_agent.items()}
    oracle, c_base = cost["oracle"], cost[algo]
    episodes = oracle.size
    print(f"\n{env_id}: {episodes} seeds from {first_seed}; dB/step; base {base}")
    print(
        f"{'agent':32s} {'regret':>14s} {'vs base':>15s} {'better/worse':>12s} "
        f"{'decision p50 s':>14s} {'p95 s':>7s}"
    )
    out = []
    for name in variants:
        if name == "oracle":
            continue
        c = cost[name]
        g, g_ci = mean_ci(c - oracle)
        d, d_ci = mean_ci(c - c_base) if name != algo else (0.0, 0.0)
        dec50 = float(np.median([r.decision_p50_s for r in by_agent[name]]))
        dec95 = float(np.median([r.decision_p95_s for r in by_agent[name]]))
        wins = f"{int((c < c_base).sum())}/{int((c > c_base).sum())}"
        out.append(
            {
                **_agent_row("rollout_rl", env_id, name, variants[name], first_seed, c, oracle),
                "vs_base": d,
                "vs_base_ci": d_ci,
                "better_worse": wins,
                "decision_p50_s": dec50,
                "decision_p95_s": dec95,
                "per_seed_vs_base": (c - c_base).tolist(),
            }
        )
        print(
            f"{name:32s} {g:7.3f} ± {g_ci:4.2f} {d:8.3f} ± {d_ci:4.2f} {wins:>12s} "
            f"{dec50:14.3f} {dec95:7.3f}",
            flush=True,
        )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--part",
        choices=[
            "timing",
            "quality",
            "window",
            "replan",
            "replan_known",
            "noise",
            "grid",
            "horizon_tma",
            "terminal",
            "rollout_rl",
            "defaults",
            "all",
        ],
        default="all",
    )
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--env", action="append", help="env ids for the quality and terminal parts")
    parser.add_argument(
        "--first-seed", type=int, default=1000, help="first seed of the terminal and defaults parts"
    )
    parser.add_argument("--workers", type=int, default=1, help="parallel jobs (terminal part)")
    parser.add_argument(
        "--agents",
        nargs="+",
        choices=sorted(TERMINAL_VARIANTS),
        help="variants of the terminal part (default: all; oracle is always run)",
    )
    parser.add_argument(
        "--samples",
        type=int,
        nargs="+",
        default=[16, 32],
        help="sampled futures S of the rollout_rl part (the largest also with margin 2)",
    )
    parser.add_argument("--json")
    args = parser.parse_args()
    if args.episodes < 2:
        parser.error(f"--episodes: got {args.episodes}; allowed: >= 2 (a paired CI needs two)")
    rows: list = []
    if args.part in ("timing", "all"):
        timing_part(rows)
    if args.part in ("quality", "all"):
        quality_part(rows, args.episodes, args.env or sorted(bot_env.SCENARIO_IDS))
    if args.part in ("window", "all"):
        window_part(rows, args.episodes)
    if args.part in ("replan", "all"):
        replan_part(rows, args.episodes)
    if args.part in ("replan_known", "all"):
        replan_known_part(rows, args.episodes)
    if args.part in ("noise", "all"):
        noise_part(rows, args.episodes)
    if args.part in ("grid", "all"):
        grid_part(rows, args.episodes)
    if args.part == "horizon_tma":  # slow (about 2 s per replan at H = 10): not in "all"
        horizon_tma_part(rows, args.episodes)
    if args.part == "terminal":  # the whole-mission planners: hours over 4 scenarios
        envs = args.env or ["bot_env/Scenario3-v0", "bot_env/Scenario4-v0"]
        variants = None
        if args.agents:
            keep = {"oracle", "open_loop", *args.agents}
            variants = {k: v for k, v in TERMINAL_VARIANTS.items() if k in keep}
        terminal_part(rows, args.episodes, envs, args.first_seed, args.workers, variants)
    if args.part == "rollout_rl":  # rollout over a committed RL policy: about an hour
        envs = args.env or ["bot_env/Scenario3-v0", "bot_env/Scenario4-v0"]
        samples = tuple(args.samples)
        rollout_rl_part(rows, args.episodes, envs, args.first_seed, args.workers, samples)
    if args.part == "defaults":  # whole episodes of the default planner: timing only
        envs = args.env or sorted(bot_env.SCENARIO_IDS)
        defaults_part(rows, args.episodes, envs, args.first_seed)
    write_json(args.json, rows)


if __name__ == "__main__":
    main()
