"""``bot compare``: every agent, classical and learned, on every scenario, on common seeds.

One experiment file (``configs/experiments/paper.yaml``) names the envs, the agents, the RL
models and the seeds; :func:`run_compare` evaluates them (in parallel through
:mod:`agents.parallel`), aggregates, draws and writes a report in Markdown and HTML:

* per scenario, the table of mean cost ± 95% CI, regret against the oracle, the paired
  difference against the planner with a t-test and a Wilcoxon signed-rank p-value,
  detection and counter-detection %, TMA RMSE; a bar chart of the regrets; the RL learning
  curves against the planner's level; one episode drawn like the paper's figures and its
  animation;
* compute: the planner's replanning and decision times, the RL policies' training steps,
  training wall time and inference time;
* the fairness statement.

An RL algorithm is evaluated with each of its trained models (one per training seed) on
every episode; its cost on an episode is the mean over its models, so it stays paired with
the other agents, and the spread between its models is reported beside it.
"""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from agents.evaluation import (
    AGENT_FACTORIES,
    ORACLE_AGENT,
    EpisodeResult,
    evaluate,
    summarize,
    write_results,
)
from agents.parallel import check_backend, default_workers, run_jobs
from agents.report import Block, to_markdown, write_report
from bot_env.paths import config_dir
from bot_env.validation import ConfigError, as_int, check_keys, fail

FAIRNESS = (
    "**Fairness.** Every agent acts in the same env, through the same action lattice and "
    "feasibility mask, is scored by the same cost, and sees the same episodes (episode i of "
    "every agent uses env seed `seed + i`: the same target motion, measurement noise and "
    "detection draws). The RL policies observe what the planner uses: the carrier's state "
    "and, in scenarios 3–4, the onboard TMA estimate and covariance (never the true target "
    "state); in scenarios 1–2 both are given the true target state. The RL policies were "
    "trained on other seeds than the ones evaluated here. The oracle is privileged — it "
    "knows each episode's true future target path — and is only a lower bound on the cost of "
    "any causal policy."
)


@dataclass(frozen=True)
class ExperimentConfig:
    """A comparison experiment (see ``configs/experiments/paper.yaml`` for the meaning)."""

    envs: tuple[str, ...]
    agents: tuple[str, ...]
    rl_models: Path | None
    rl_algos: tuple[str, ...]
    seed: int
    episodes: int
    quick_episodes: int
    reference: str
    media_agent: str
    media_seed: int
    animations: bool
    fps: int
    every: int
    source: str


def load_experiment(path: str | Path | None = None) -> ExperimentConfig:
    """Read and validate an experiment YAML (a path, or a name in ``configs/experiments``)."""
    import bot_env

    if path is None:
        path = "paper"
    p = Path(path)
    if not p.exists() and p.suffix == "" and (config_dir() / "experiments" / f"{p}.yaml").exists():
        p = config_dir() / "experiments" / f"{p}.yaml"
    if not p.exists():
        shipped = sorted(q.stem for q in (config_dir() / "experiments").glob("*.yaml"))
        raise fail("config", str(path), f"an experiment YAML file or one of {shipped}")
    try:
        raw = yaml.safe_load(p.read_text())
    except yaml.YAMLError as err:
        raise ConfigError(f"config: {p} is not valid YAML ({err})") from None
    d = check_keys(
        raw,
        "experiment",
        required=["envs", "agents", "seed", "episodes"],
        optional=["rl", "quick_episodes", "reference", "media"],
    )
    envs = d["envs"]
    if envs == "all":
        envs = sorted(bot_env.SCENARIO_IDS)
    if isinstance(envs, str):
        envs = [envs]
    if not isinstance(envs, list) or not envs:
        raise fail("experiment.envs", envs, f"'all' or a list from {sorted(bot_env.SCENARIO_IDS)}")
    for e in envs:
        if e not in bot_env.SCENARIO_IDS:
            raise fail("experiment.envs", e, f"one of {sorted(bot_env.SCENARIO_IDS)} or 'all'")
    agents = d["agents"]
    if not isinstance(agents, list) or not agents:
        raise fail("experiment.agents", agents, f"a list from {sorted(AGENT_FACTORIES)}")
    for a in agents:
        if a not in AGENT_FACTORIES:
            raise fail("experiment.agents", a, f"one of {sorted(AGENT_FACTORIES)}")
    rl = check_keys(d.get("rl") or {}, "experiment.rl", optional=["models", "algos"])
    from agents.rl import ALGOS

    algos = rl.get("algos", [])
    if not isinstance(algos, list):
        raise fail("experiment.rl.algos", algos, f"a list from {list(ALGOS)}")
    for a in algos:
        if a not in ALGOS:
            raise fail("experiment.rl.algos", a, f"one of {list(ALGOS)}")
    reference = d.get("reference", "mdp")
    if reference not in agents:
        raise fail("experiment.reference", reference, f"one of the agents {agents}")
    media = check_keys(
        d.get("media") or {},
        "experiment.media",
        optional=["agent", "seed", "animations", "fps", "every"],
    )
    media_agent = media.get("agent", reference)
    if media_agent not in AGENT_FACTORIES:
        raise fail("experiment.media.agent", media_agent, f"one of {sorted(AGENT_FACTORIES)}")
    animations = media.get("animations", True)
    if not isinstance(animations, bool):
        raise fail("experiment.media.animations", animations, "true or false")
    seed = as_int(d["seed"], "experiment.seed", ge=0)
    return ExperimentConfig(
        envs=tuple(envs),
        agents=tuple(agents),
        rl_models=Path(rl["models"]) if algos and "models" in rl else None,
        rl_algos=tuple(algos),
        seed=seed,
        episodes=as_int(d["episodes"], "experiment.episodes", ge=1),
        quick_episodes=as_int(d.get("quick_episodes", 5), "experiment.quick_episodes", ge=1),
        reference=reference,
        media_agent=media_agent,
        media_seed=as_int(media.get("seed", seed), "experiment.media.seed", ge=0),
        animations=animations,
        fps=as_int(media.get("fps", 4), "experiment.media.fps", ge=1, le=50),
        every=as_int(media.get("every", 1), "experiment.media.every", ge=1),
        source=str(p),
    )


def read_manifest(models: Path) -> list[dict]:
    """The records of ``models/manifest.json`` (written by ``scripts/train_baselines.py``)."""
    path = Path(models) / "manifest.json"
    if not path.exists():
        raise fail(
            "rl.models",
            str(models),
            "a folder with a manifest.json of trained models (scripts/train_baselines.py), "
            "or run without RL (--no-rl)",
        )
    try:
        records = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise ConfigError(f"rl.models: {path} is not valid JSON ({err})") from None
    if not isinstance(records, list):
        raise fail("rl.models manifest", type(records).__name__, "a JSON list of records")
    return records


def rl_specs(models: Path, algos: Sequence[str], env_id: str) -> dict[str, list[dict]]:
    """For each algorithm, its trained models for ``env_id``: records with ``label``,
    ``spec`` (``ALGO:PATH`` for :func:`agents.evaluation.make_agent`), ``timesteps`` and
    ``wall_time_s``."""
    manifest = read_manifest(models)
    out: dict[str, list[dict]] = {}
    for algo in algos:
        recs = sorted(
            (r for r in manifest if r.get("algo") == algo and r.get("env") == env_id),
            key=lambda r: r["seed"],
        )
        if not recs:
            raise fail(
                "rl.algos",
                algo,
                f"an algorithm with models for {env_id} in {Path(models) / 'manifest.json'}",
            )
        out[algo] = [
            {
                "label": f"{algo}[{r['seed']}]",
                "spec": f"{algo}:{Path(models) / r['model']}",
                "train_seed": int(r["seed"]),
                "timesteps": int(r["timesteps"]),
                "wall_time_s": float(r["wall_time_s"]),
                "curve": str(Path(models) / Path(r["model"]).with_suffix(""))
                + ".learning_curve.csv",
            }
            for r in recs
        ]
    return out


def aggregate_models(
    results: Sequence[EpisodeResult], algo: str, labels: Sequence[str]
) -> list[EpisodeResult]:
    """One result per episode seed for ``algo``: the mean of its models' results."""
    by_seed: dict[int, list[EpisodeResult]] = {}
    for r in results:
        if r.agent in labels:
            by_seed.setdefault(r.seed, []).append(r)
    out = []
    for _, group in sorted(by_seed.items()):

        def mean(key: str, group=group) -> float:
            vals = [getattr(r, key) for r in group]
            return float(np.mean(vals)) if all(np.isfinite(vals)) else float("nan")

        out.append(
            replace(
                group[0],
                agent=algo,
                mean_cost=mean("mean_cost"),
                detection_fraction=mean("detection_fraction"),
                counter_detection_fraction=mean("counter_detection_fraction"),
                replaced_fraction=mean("replaced_fraction"),
                tma_rmse_m=mean("tma_rmse_m"),
                decision_p50_s=mean("decision_p50_s"),
                decision_p95_s=float(max(r.decision_p95_s for r in group)),
            )
        )
    return out


def learning_curve(
    path: str | Path, reward_scale: float, steps_per_episode: int
) -> tuple[np.ndarray, np.ndarray]:
    """Training steps and mean cost per step (dB) of a run's ``learning_curve.csv``.

    The CSV holds the mean evaluation episode return; the env's reward is
    ``-reward_scale * cost`` per step, so cost = -return / (reward_scale * steps).
    """
    data = np.genfromtxt(path, delimiter=",", names=True)
    data = np.atleast_1d(data)
    return data["timesteps"], -data["mean_reward"] / (reward_scale * steps_per_episode)


def episode_media(
    env_id: str, agent: str, seed: int, out: str, animate: bool, fps: int, every: int = 1
) -> dict[str, Any]:
    """Run one episode of ``agent`` and draw it (PNG) and, if ``animate``, animate it (GIF).

    A job for :func:`agents.parallel.run_jobs`; returns the file names (relative to ``out``)
    and the episode's mean cost.
    """
    import gymnasium as gym

    from agents.evaluation import make_agent, run_episode
    from bot_env.render.episode import save_episode_png

    out_dir = Path(out)
    env = gym.make(env_id)
    result = run_episode(env, make_agent(agent, env, seed), seed, env_id)
    stem = f"episode_{env_id.split('/')[-1]}_{agent}_seed{seed}"
    save_episode_png(env.unwrapped, out_dir / f"{stem}.png", dpi=70)
    media: dict[str, Any] = {"png": f"{stem}.png", "mean_cost": result.mean_cost}
    if animate:
        from bot_env.render.animation import episode_frames, save_gif

        gif = save_gif(episode_frames(env.unwrapped, every=every), out_dir / f"{stem}.gif", fps=fps)
        media["gif"] = f"{stem}.gif"
        media["gif_kb"] = Path(gif).stat().st_size / 1024
    env.close()
    return media


def _fmt(x: float, ci: float | None = None, digits: int = 2) -> str:
    if x is None or not np.isfinite(x):
        return "–"
    return (
        f"{x:.{digits}f} ± {ci:.{digits}f}"
        if ci is not None and np.isfinite(ci)
        else f"{x:.{digits}f}"
    )


def _p(x: float | None) -> str:
    return "–" if x is None or not np.isfinite(x) else f"{x:.2g}"


def run_compare(
    config: ExperimentConfig,
    out: Path,
    *,
    quick: bool = False,
    episodes: int | None = None,
    workers: int | None = None,
    backend: str = "local",
    ray_address: str | None = None,
    use_rl: bool = True,
    animations: bool | None = None,
    progress: bool = True,
    command: str = "bot compare",
) -> dict[str, Any]:
    """Run the experiment and write the report into ``out``.

    Returns
    -------
    dict
        ``rows`` (the summary rows), ``report`` (path of report.md), ``elapsed_s``.
    """
    import gymnasium as gym

    from agents.compare_figures import learning_curve_chart, regret_chart

    t_start = time.perf_counter()
    workers = default_workers() if workers is None else workers
    check_backend(backend, workers)
    n_episodes = (
        episodes if episodes is not None else (config.quick_episodes if quick else config.episodes)
    )
    n_episodes = as_int(n_episodes, "episodes", ge=1)
    animate = config.animations if animations is None else animations
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    use_rl = use_rl and bool(config.rl_algos) and config.rl_models is not None

    all_results: list[EpisodeResult] = []
    model_results: list[EpisodeResult] = []
    rl_info: dict[str, dict[str, list[dict]]] = {}
    for env_id in config.envs:
        specs = rl_specs(config.rl_models, config.rl_algos, env_id) if use_rl else {}
        rl_info[env_id] = specs
        pairs: list[str | tuple[str, str]] = list(config.agents)
        pairs += [(m["label"], m["spec"]) for models in specs.values() for m in models]
        results = evaluate(
            env_id,
            pairs,
            n_episodes,
            config.seed,
            progress=progress,
            workers=workers,
            backend=backend,
            ray_address=ray_address,
        )
        labels = {m["label"] for models in specs.values() for m in models}
        model_results += [r for r in results if r.agent in labels]
        all_results += [r for r in results if r.agent not in labels]
        for algo, models in specs.items():
            all_results += aggregate_models(results, algo, [m["label"] for m in models])
    rows = summarize(all_results, reference=config.reference)
    for row in rows:
        models = rl_info.get(row["env"], {}).get(row["agent"])
        if models:
            row["model_spread"] = model_spread(
                [r for r in model_results if r.env_id == row["env"]], [m["label"] for m in models]
            )
    write_results(all_results, rows, out)
    if model_results:
        (out / "episodes_rl_models.json").write_text(
            json.dumps([r.__dict__ for r in model_results], indent=2)
        )

    media_jobs = [
        (e, config.media_agent, config.media_seed, str(out), animate, config.fps, config.every)
        for e in config.envs
    ]
    media = dict(
        zip(
            config.envs,
            run_jobs(
                episode_media,
                media_jobs,
                workers=workers,
                backend=backend,
                ray_address=ray_address,
                progress=progress,
                desc="figures",
            ),
            strict=True,
        )
    )

    blocks: list[Block] = []
    agent_order = list(config.agents) + list(config.rl_algos if use_rl else [])
    by_env = {e: {r["agent"]: r for r in rows if r["env"] == e} for e in config.envs}
    elapsed = time.perf_counter() - t_start
    blocks += _header_blocks(config, command, n_episodes, workers, backend, elapsed)
    summary = _summary_blocks(config, by_env, agent_order)
    blocks += summary
    (out / "summary.md").write_text(to_markdown(summary))
    for env_id in config.envs:
        env = gym.make(env_id)
        scen = env.unwrapped.scenario
        env.close()
        env_rows = by_env[env_id]
        short = env_id.split("/")[-1]
        blocks.append(
            ("h2", f"{env_id}: {scen.description}" if getattr(scen, "description", "") else env_id)
        )
        blocks.append(("table", *_scenario_table(env_rows, agent_order, config.reference)))
        chart = regret_chart(
            env_rows, agent_order, env_id, out / f"regret_{short}.png", classical=config.agents
        )
        blocks.append(
            (
                "img",
                chart.name,
                f"{env_id}: regret against the oracle (dB/step), mean ± 95% CI over "
                f"{n_episodes} paired episodes.",
            )
        )
        curves = {}
        for algo, models in rl_info.get(env_id, {}).items():
            curves[algo] = [
                learning_curve(m["curve"], scen.reward_scale, scen.horizon_steps)
                for m in models
                if Path(m["curve"]).exists()
            ]
        if any(curves.values()):
            levels = {
                a: env_rows[a]["cost"]
                for a in ("ce_mpc", config.reference, ORACLE_AGENT)
                if a in env_rows
            }
            lc = learning_curve_chart(curves, levels, env_id, out / f"learning_{short}.png")
            blocks.append(
                (
                    "img",
                    lc.name,
                    f"{env_id}: RL learning curves (mean cost per step on the training runs' own "
                    "held-out evaluation seeds, one line per training seed) against the levels of "
                    "the planner, CE-MPC and the oracle on this comparison's seeds.",
                )
            )
        m = media[env_id]
        blocks.append(
            (
                "img",
                m["png"],
                f"{env_id}: one episode of `{config.media_agent}` (seed {config.media_seed}), "
                f"mean cost {m['mean_cost']:.2f} dB.",
            )
        )
        if "gif" in m:
            blocks.append(
                (
                    "img",
                    m["gif"],
                    f"{env_id}: the same episode, animated ({m['gif_kb']:.0f} KB): top view with "
                    "the TMA 2σ ellipse; the target's diagram with the carrier's (range, depth) "
                    "history; the carrier's own diagram at its present depth with the target "
                    "marked.",
                )
            )
    blocks += _compute_blocks(config, by_env, rl_info, agent_order)
    blocks.append(("h2", "Fairness"))
    blocks.append(("p", FAIRNESS))
    report = write_report(blocks, out, "bot_env comparison")
    return {
        "rows": rows,
        "report": report,
        "elapsed_s": time.perf_counter() - t_start,
        "media": media,
    }


def _header_blocks(config, command, n_episodes, workers, backend, elapsed) -> list[Block]:
    from agents.rl import library_versions

    versions = ", ".join(f"{k} {v}" for k, v in library_versions().items())
    return [
        ("h1", "bot_env: planner against classical and learned baselines"),
        (
            "p",
            f"Command: `{command}` (experiment `{config.source}`); {n_episodes} episodes per "
            f"(scenario, agent), seeds {config.seed}–{config.seed + n_episodes - 1}; {workers} "
            f"worker(s), backend {backend}; {elapsed:.0f} s on {os.cpu_count()} CPU(s), "
            f"{platform.processor() or platform.machine()}. Versions: {versions}.",
        ),
        (
            "p",
            "Cost: the mean stage cost over the controlled steps, in dB (lower is better). Mean ± "
            "95% Student-t CI over episodes; regret and Δ are paired over the same episodes; "
            "p-values from a paired t-test and a Wilcoxon signed-rank test against the reference "
            "agent `" + config.reference + "`.",
        ),
    ]


def _summary_blocks(config, by_env, agent_order) -> list[Block]:
    header = ["agent"] + [e.split("/")[-1] for e in config.envs]
    rows = []
    for a in agent_order:
        cells = [f"**{a}**" if a == config.reference else a]
        for e in config.envs:
            r = by_env[e].get(a)
            if r is None:
                cells.append("–")
            elif a == ORACLE_AGENT:
                cells.append(f"{r['cost']:.2f} dB")
            else:
                cells.append("+" + _fmt(r.get("regret", float("nan")), r.get("regret_ci"), 3))
        rows.append(cells)
    return [
        ("h2", "Summary: regret against the oracle (dB per step)"),
        (
            "p",
            "The oracle row is its mean cost; the others are paired regrets (agent − oracle) "
            "with 95% CIs.",
        ),
        ("table", header, rows),
    ]


def _scenario_table(
    env_rows: dict, agent_order: Sequence[str], reference: str
) -> tuple[list, list]:
    header = [
        "agent",
        "n",
        "mean cost (dB)",
        "regret vs oracle",
        f"Δ vs {reference}",
        "p (t)",
        "p (Wilcoxon)",
        "detect %",
        "counter-det %",
        "TMA RMSE (m)",
        "infeasible %",
    ]
    rows = []
    for a in agent_order:
        r = env_rows.get(a)
        if r is None:
            continue
        rmse = f"{r['tma_rmse_m']:.0f}" if np.isfinite(r["tma_rmse_m"]) else "–"
        rows.append(
            [
                a,
                str(r["episodes"]),
                _fmt(r["cost"], r["cost_ci"]),
                _fmt(r.get("regret", float("nan")), r.get("regret_ci"), 3),
                _fmt(r.get("vs_reference", float("nan")), r.get("vs_reference_ci"), 3),
                _p(r.get("p_value")),
                _p(r.get("p_wilcoxon")),
                f"{r['detection_pct']:.0f}",
                f"{r['counter_detection_pct']:.0f}",
                rmse,
                f"{r['infeasible_pct']:.1f}",
            ]
        )
    return header, rows


def _compute_blocks(config, by_env, rl_info, agent_order) -> list[Block]:
    header = [
        "env",
        "agent",
        "replan p50 (s)",
        "decision p50 (ms)",
        "decision p95 (ms)",
        "training steps",
        "training wall (s)",
        "model spread (dB)",
    ]
    rows = []
    for e in config.envs:
        for a in agent_order:
            r = by_env[e].get(a)
            if r is None:
                continue
            models = rl_info.get(e, {}).get(a, [])
            steps = f"{models[0]['timesteps']:,}" if models else "–"
            wall = f"{np.mean([m['wall_time_s'] for m in models]):.0f}" if models else "–"
            spread = _fmt(r.get("model_spread", float("nan")), None, 3) if models else "–"
            rep = f"{r['replan_p50_s']:.3f}" if np.isfinite(r["replan_p50_s"]) else "–"
            rows.append(
                [
                    e.split("/")[-1],
                    a,
                    rep,
                    f"{r['decision_p50_ms']:.2f}",
                    f"{r['decision_p95_ms']:.2f}",
                    steps,
                    wall,
                    spread,
                ]
            )
    return [
        ("h2", "Compute"),
        (
            "p",
            "Replanning and decision times are wall times measured during the episodes (medians "
            "over episodes of the per-episode p50; the p95 column is the worst per-episode p95); "
            "with several workers they share the machine. Training steps and wall time (mean over "
            "the training seeds) come from the models' manifest; model spread is the standard "
            "deviation, over the training seeds, of each model's mean cost on these episodes.",
        ),
        ("table", header, rows),
    ]


def model_spread(model_results: Sequence[EpisodeResult], labels: Sequence[str]) -> float:
    """Standard deviation over models of each model's mean cost (dB)."""
    means = [np.mean([r.mean_cost for r in model_results if r.agent == lab]) for lab in labels]
    return float(np.std(means, ddof=1)) if len(means) > 1 else float("nan")


__all__ = [
    "ExperimentConfig",
    "aggregate_models",
    "episode_media",
    "learning_curve",
    "load_experiment",
    "model_spread",
    "rl_specs",
    "run_compare",
]
