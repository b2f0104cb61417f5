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
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from agents.evaluation import (
    AGENT_FACTORIES,
    ORACLE_AGENT,
    EpisodeResult,
    evaluate_jobs,
    summarize,
    write_results,
)
from agents.parallel import check_backend, default_workers, run_jobs
from agents.report import Block, to_markdown, write_report
from bot_env.paths import config_dir
from bot_env.validation import ConfigError, as_int, check_keys, fail

# GIF palette of the report's animations (``media.colors``): smaller than ``bot render``'s
# 64 (bot_env.render.animation.DEFAULT_COLORS) to keep the embedded GIFs a few hundred KB.
REPORT_GIF_COLORS = 32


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
    colors: int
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
    check_env_ids(envs, "experiment.envs")
    agents = d["agents"]
    if not isinstance(agents, list) or not agents:
        raise fail("experiment.agents", agents, f"a list from {sorted(AGENT_FACTORIES)}")
    for a in agents:
        if a not in AGENT_FACTORIES:
            raise fail("experiment.agents", a, f"one of {sorted(AGENT_FACTORIES)}")
    _no_duplicates(agents, "experiment.agents")
    if ORACLE_AGENT not in agents:
        raise fail(
            "experiment.agents", agents, f"a list that includes {ORACLE_AGENT!r} (regrets need it)"
        )
    rl = check_keys(d.get("rl") or {}, "experiment.rl", optional=["models", "algos"])
    from agents.rl import ALGOS

    algos = rl.get("algos", [])
    if not isinstance(algos, list):
        raise fail("experiment.rl.algos", algos, f"a list from {list(ALGOS)}")
    for a in algos:
        if a not in ALGOS:
            raise fail("experiment.rl.algos", a, f"one of {list(ALGOS)}")
    _no_duplicates(algos, "experiment.rl.algos")
    if algos and "models" not in rl:
        raise ConfigError(
            f"experiment.rl: algos {algos} given without `models`; allowed: a models folder "
            "with a manifest.json, or no rl section"
        )
    reference = d.get("reference", "mdp")
    if reference not in agents:
        raise fail("experiment.reference", reference, f"one of the agents {agents}")
    media = check_keys(
        d.get("media") or {},
        "experiment.media",
        optional=["agent", "seed", "animations", "fps", "every", "colors"],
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
        rl_models=Path(str(rl["models"])) if algos else None,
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
        colors=as_int(
            media.get("colors", REPORT_GIF_COLORS), "experiment.media.colors", ge=2, le=255
        ),
        source=str(p),
    )


def check_env_ids(envs: Sequence[str], field: str) -> None:
    """Every id registered, none twice (a repeated env would double its episodes)."""
    import bot_env

    for e in envs:
        if e not in bot_env.SCENARIO_IDS:
            raise fail(field, e, f"one of {sorted(bot_env.SCENARIO_IDS)} or 'all'")
    _no_duplicates(envs, field)


def _no_duplicates(items: Sequence[str], field: str) -> None:
    repeated = sorted({x for x in items if list(items).count(x) > 1})
    if repeated:
        raise fail(field, list(items), f"each entry once (repeated: {repeated})")


def resolve_models(models: Path) -> Path:
    """An absolute models folder: ``models`` as given if it exists (relative to the current
    directory), else relative to the project root (the folder holding ``configs/``)."""
    models = Path(models)
    for candidate in (models, config_dir().parent / models):
        if (candidate / "manifest.json").exists():
            return candidate.resolve()
    raise fail(
        "rl.models",
        str(models),
        f"a folder with a manifest.json of trained models (looked in {models.resolve()} and "
        f"{(config_dir().parent / models).resolve()}; scripts/train_baselines.py writes one), "
        "or run without RL (--no-rl)",
    )


def read_manifest(models: Path) -> list[dict]:
    """The records of ``models/manifest.json`` (written by ``scripts/train_baselines.py``)."""
    path = resolve_models(models) / "manifest.json"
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
    models = resolve_models(models)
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
    env_id: str,
    agent: str,
    seed: int,
    animate: bool,
    fps: int,
    every: int = 1,
    colors: int = REPORT_GIF_COLORS,
) -> dict[str, Any]:
    """Run one episode of ``agent``, draw it (PNG) and, if ``animate``, animate it (GIF).

    A job for :func:`agents.parallel.run_jobs`. The files are returned as bytes (and written
    by the caller), so the job can run on any node of a cluster.
    """
    import tempfile

    import gymnasium as gym

    from agents.evaluation import make_agent, run_episode
    from bot_env.render.episode import save_episode_png

    env = gym.make(env_id)
    result = run_episode(env, make_agent(agent, env, seed), seed, env_id)
    stem = f"episode_{env_id.split('/')[-1]}_{agent}_seed{seed}"
    files: dict[str, bytes] = {}
    with tempfile.TemporaryDirectory() as tmp:
        png = save_episode_png(env.unwrapped, Path(tmp) / f"{stem}.png", dpi=70)
        files[png.name] = png.read_bytes()
        if animate:
            from bot_env.render.animation import episode_frames, save_gif

            frames = episode_frames(env.unwrapped, every=every)
            gif = save_gif(frames, Path(tmp) / f"{stem}.gif", fps=fps, colors=colors)
            files[Path(gif).name] = Path(gif).read_bytes()
    env.close()
    return {"files": files, "stem": stem, "mean_cost": result.mean_cost}


def _fmt(x: float | None, ci: float | None = None, digits: int = 2, sign: bool = False) -> str:
    if x is None or not np.isfinite(x):
        return "–"
    text = f"{x:+.{digits}f}" if sign else f"{x:.{digits}f}"
    return f"{text} ± {ci:.{digits}f}" if ci is not None and np.isfinite(ci) else text


def _p(x: float | None) -> str:
    return "–" if x is None or not np.isfinite(x) else f"{x:.2g}"


def _training_seed_ranges(rl_info: dict[str, dict[str, list[dict]]]) -> list[tuple[int, int]]:
    """Integer env seeds the RL runs reset with: ``[s, s + n_envs)`` for the training envs
    and ``EVAL_SEED_OFFSET + s`` for their evaluation env (later resets continue the
    generators and use no integer seed)."""
    from agents.rl import EVAL_SEED_OFFSET, load_hyperparameters

    ranges = []
    for env_id, by_algo in rl_info.items():
        for algo, models in by_algo.items():
            n_envs = int(load_hyperparameters(algo, env_id).get("n_envs", 8))
            for m in models:
                s = m["train_seed"]
                ranges += [(s, s + n_envs - 1), (EVAL_SEED_OFFSET + s, EVAL_SEED_OFFSET + s)]
    return ranges


def fairness_text(config: ExperimentConfig, rl_info: dict, n_episodes: int) -> str:
    """The fairness statement of the report, with the seed check computed, not assumed."""
    lo, hi = config.seed, config.seed + n_episodes - 1
    overlap = [r for r in _training_seed_ranges(rl_info) if r[0] <= hi and lo <= r[1]]
    if not rl_info or not any(rl_info.values()):
        seeds = ""
    elif overlap:
        seeds = (
            f" **Warning:** the evaluation seeds {lo}–{hi} overlap seeds the RL runs were "
            f"trained or selected on ({sorted(set(overlap))[:4]}...); choose `seed` elsewhere."
        )
    else:
        seeds = (
            f" The evaluation seeds {lo}–{hi} are disjoint from every integer seed the RL "
            "runs reset their training and evaluation envs with (checked from the manifest "
            "and the hyperparameter files)."
        )
    return (
        "Every agent acts in the same env through the same action lattice and is scored by "
        "the same cost on the same episodes: episode i of every agent uses env seed "
        "`seed + i` (the same target motion, measurement noise and detection draws), and each "
        "agent's own randomness is a separate stream derived from that seed. The env applies "
        "the same feasibility rule to everyone: the planners, the baselines and MaskablePPO "
        "choose among feasible moves (the action mask); PPO and DQN act unmasked and the env "
        "replaces an infeasible move by the nearest feasible one (the `infeasible %` "
        "column). Observation: in scenarios 1–2 every agent is given the true target state; "
        "in scenarios 3–4 no causal agent sees it — the planner and the baselines use the "
        "onboard TMA posterior (mean and full covariance), the RL policies its observation "
        "vector (TMA mean, position standard deviations and correlation, clipped to the "
        "observation bounds). An RL row is the mean over its models (one per training seed) "
        "on each episode, so its CI is over episodes for these models; the per-model table "
        "shows the spread between training seeds." + seeds + " The oracle is privileged — it "
        "knows each episode's true future target path — and is only a lower bound on the "
        "cost of any causal policy."
    )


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

    Everything is checked before anything runs (agents, envs, models of every scenario);
    then all (env, agent, seeds) jobs and the figure jobs go to one
    :func:`agents.parallel.run_jobs` call each, on one Ray session when ``backend="ray"``.

    Returns
    -------
    dict
        ``rows`` (the summary rows), ``report`` (path of report.md), ``elapsed_s``.
    """
    t_start = time.perf_counter()
    workers = default_workers() if workers is None else workers
    check_backend(backend, workers)
    n_episodes = config.quick_episodes if quick else config.episodes
    n_episodes = as_int(n_episodes if episodes is None else episodes, "episodes", ge=1)
    check_env_ids(config.envs, "envs")
    animate = config.animations if animations is None else animations
    out = Path(out)
    use_rl = use_rl and bool(config.rl_algos) and config.rl_models is not None
    rl_info = {
        e: (rl_specs(config.rl_models, config.rl_algos, e) if use_rl else {}) for e in config.envs
    }
    pairs_by_env = {
        e: [(a, a) for a in config.agents]
        + [(m["label"], m["spec"]) for models in rl_info[e].values() for m in models]
        for e in config.envs
    }
    for e, pairs in pairs_by_env.items():  # fail fast: bad names, unreadable models
        check_agents(e, [spec for _, spec in pairs])
    out.mkdir(parents=True, exist_ok=True)

    started_ray = False
    if backend == "ray":
        import ray

        if not ray.is_initialized():
            kwargs = {"address": ray_address} if ray_address else {"num_cpus": workers}
            ray.init(include_dashboard=False, log_to_driver=False, **kwargs)
            started_ray = True
    try:
        parallel = {"workers": workers, "backend": backend, "ray_address": ray_address}
        results = evaluate_jobs(
            pairs_by_env, n_episodes, config.seed, progress=progress, **parallel
        )
        media_jobs = [
            (
                e,
                config.media_agent,
                config.media_seed,
                animate,
                config.fps,
                config.every,
                config.colors,
            )
            for e in config.envs
        ]
        media_list = run_jobs(
            episode_media, media_jobs, progress=progress, desc="figures", **parallel
        )
    finally:
        if started_ray:
            ray.shutdown()
    media = {}
    for env_id, m in zip(config.envs, media_list, strict=True):
        for name, data in m["files"].items():
            (out / name).write_bytes(data)
        media[env_id] = {
            "png": f"{m['stem']}.png",
            "gif": f"{m['stem']}.gif" if f"{m['stem']}.gif" in m["files"] else None,
            "gif_kb": len(m["files"].get(f"{m['stem']}.gif", b"")) / 1024,
            "mean_cost": m["mean_cost"],
        }

    labels = {m["label"]: algo for e in rl_info for algo, ms in rl_info[e].items() for m in ms}
    model_results = [r for r in results if r.agent in labels]
    all_results = [r for r in results if r.agent not in labels]
    for e in config.envs:
        for algo, models in rl_info[e].items():
            env_results = [r for r in model_results if r.env_id == e]
            all_results += aggregate_models(env_results, algo, [m["label"] for m in models])
    rows = summarize(all_results, reference=config.reference)
    model_rows = summarize(
        model_results + [r for r in all_results if r.agent == ORACLE_AGENT],
        reference=config.reference,
    )
    model_rows = [r for r in model_rows if r["agent"] in labels]
    for row in rows:
        models = rl_info.get(row["env"], {}).get(row["agent"])
        if models:
            row["model_spread"] = model_spread(
                [r for r in model_results if r.env_id == row["env"]], [m["label"] for m in models]
            )
    write_results(all_results, rows, out)
    if model_results:
        (out / "episodes_rl_models.json").write_text(
            json.dumps([asdict(r) for r in model_results], indent=2)
        )
        (out / "summary_rl_models.json").write_text(json.dumps(model_rows, indent=2))

    agent_order = list(config.agents) + [a for a in config.rl_algos if use_rl]
    by_env = {e: {r["agent"]: r for r in rows if r["env"] == e} for e in config.envs}
    elapsed = time.perf_counter() - t_start
    blocks: list[Block] = _header_blocks(config, command, n_episodes, workers, backend, elapsed)
    summary = _summary_blocks(config, by_env, agent_order)
    blocks += summary
    (out / "summary.md").write_text(to_markdown(summary))
    for env_id in config.envs:
        blocks += _scenario_blocks(
            config,
            env_id,
            by_env[env_id],
            agent_order,
            rl_info[env_id],
            model_rows,
            media[env_id],
            n_episodes,
            out,
        )
    blocks += _compute_blocks(config, by_env, rl_info, agent_order)
    blocks += [("h2", "Fairness"), ("p", fairness_text(config, rl_info, n_episodes))]
    report = write_report(blocks, out, "bot_env comparison")
    return {"rows": rows, "report": report, "elapsed_s": time.perf_counter() - t_start}


def check_agents(env_id: str, specs: Sequence[str]) -> None:
    """Build every agent once on ``env_id`` (bad names and unreadable models fail here)."""
    import gymnasium as gym

    from agents.evaluation import make_agent

    env = gym.make(env_id)
    for spec in specs:
        make_agent(spec, env)
    env.close()


def _scenario_blocks(
    config, env_id, env_rows, agent_order, specs, model_rows, media, n_episodes, out
) -> list[Block]:
    import gymnasium as gym

    from agents.compare_figures import learning_curve_chart, regret_chart

    env = gym.make(env_id)
    scen = env.unwrapped.scenario
    env.close()
    short = env_id.split("/")[-1]
    blocks: list[Block] = [
        ("h2", f"{env_id}: {scen.description}" if getattr(scen, "description", "") else env_id),
        ("table", *_scenario_table(env_rows, agent_order, config.reference)),
    ]
    if specs:
        header = ["model", "training steps", "mean cost (dB)", "regret vs oracle", "infeasible %"]
        rows = [
            [
                r["agent"],
                f"{_model_steps(specs, r['agent']):,}",
                _fmt(r["cost"], r["cost_ci"]),
                _fmt(r.get("regret"), r.get("regret_ci"), 3),
                f"{r['infeasible_pct']:.1f}",
            ]
            for r in model_rows
            if r["env"] == env_id
        ]
        blocks += [
            ("p", "Each trained model separately (`algo[training seed]`), on the same episodes:"),
            ("table", header, rows),
        ]
    chart = regret_chart(
        env_rows, agent_order, env_id, out / f"regret_{short}.png", classical=config.agents
    )
    blocks.append(
        (
            "img",
            chart.name,
            f"{env_id}: regret against the oracle (dB/step), mean ± "
            f"95% CI over {n_episodes} paired episodes (red: the planner; blue: RL).",
        )
    )
    curves = {
        algo: [
            learning_curve(m["curve"], scen.reward_scale, scen.horizon_steps)
            for m in models
            if Path(m["curve"]).exists()
        ]
        for algo, models in specs.items()
    }
    if any(curves.values()):
        levels = {
            a: env_rows[a]["cost"]
            for a in ("ce_mpc", config.reference, ORACLE_AGENT)
            if a in env_rows
        }
        finals = {
            algo: (max(m["timesteps"] for m in specs[algo]), env_rows[algo]["cost"])
            for algo in curves
            if algo in env_rows
        }
        lc = learning_curve_chart(
            curves, levels, env_id, out / f"learning_{short}.png", finals=finals
        )
        blocks.append(
            (
                "img",
                lc.name,
                f"{env_id}: RL learning curves — mean cost per step on "
                "each training run's own held-out evaluation episodes (thin: one "
                "training seed; thick: their mean) — against the mean cost of the "
                "planner, CE-MPC and the oracle on this comparison's episodes; the "
                "diamonds are the final policies on this comparison's episodes, so the "
                "gap between a curve's end and its diamond is the difference between "
                "the two sets of episodes.",
            )
        )
    blocks.append(
        (
            "img",
            media["png"],
            f"{env_id}: one episode of `{config.media_agent}` "
            f"(seed {config.media_seed}), mean cost {media['mean_cost']:.2f} dB.",
        )
    )
    if media["gif"]:
        blocks.append(
            (
                "img",
                media["gif"],
                f"{env_id}: the same episode, animated "
                f"({media['gif_kb']:.0f} KB): the top view with the TMA 2σ ellipse; the "
                "target's diagram with the carrier's (range, depth) history; the "
                "carrier's own diagram at its present depth with the target marked.",
            )
        )
    return blocks


def _model_steps(specs: dict[str, list[dict]], label: str) -> int:
    return next(m["timesteps"] for ms in specs.values() for m in ms if m["label"] == label)


def _header_blocks(config, command, n_episodes, workers, backend, elapsed) -> list[Block]:
    from agents.rl import library_versions

    versions = ", ".join(f"{k} {v}" for k, v in library_versions().items())
    source = Path(config.source)
    root = config_dir().parent.resolve()
    if source.is_absolute() and source.is_relative_to(root):
        source = source.relative_to(root)  # the report reads the same on any machine
    return [
        ("h1", "bot_env: planner against classical and learned baselines"),
        (
            "p",
            f"Command: `{command}` (experiment `{source}`); {n_episodes} episodes per "
            f"(scenario, agent), seeds {config.seed}–{config.seed + n_episodes - 1}; {workers} "
            f"worker(s), backend {backend}; {elapsed:.0f} s on {os.cpu_count()} CPU(s), "
            f"{platform.processor() or platform.machine()}. Versions: {versions}.",
        ),
        (
            "p",
            "Cost: the mean stage cost over the controlled steps, in dB (lower is better). "
            "Mean ± 95% Student-t CI over episodes; regret and Δ are paired over the same "
            "episodes; p-values from a paired t-test and a Wilcoxon signed-rank test against "
            f"`{config.reference}`, uncorrected for the number of comparisons (the Wilcoxon test "
            "cannot reach p < 0.05 with fewer than 6 episodes).",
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
                cells.append(_fmt(r.get("regret"), r.get("regret_ci"), 3, sign=True))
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


def _scenario_table(env_rows: dict, agent_order: Sequence[str], reference: str):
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
                _fmt(r.get("regret"), r.get("regret_ci"), 3),
                _fmt(r.get("vs_reference"), r.get("vs_reference_ci"), 3, sign=True),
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
        "compute / episode (s)",
        "replan p50 (s)",
        "decision p50 (ms)",
        "decision max (ms)",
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
            rows.append(
                [
                    e.split("/")[-1],
                    a,
                    f"{r['compute_per_episode_s']:.3f}",
                    _fmt(r["replan_p50_s"], None, 3),
                    f"{r['decision_p50_ms']:.2f}",
                    f"{r['decision_max_ms']:.1f}",
                    f"{models[0]['timesteps']:,}" if models else "–",
                    f"{np.mean([m['wall_time_s'] for m in models]):.0f}" if models else "–",
                    _fmt(r.get("model_spread"), None, 3) if models else "–",
                ]
            )
    return [
        ("h2", "Compute"),
        (
            "p",
            "Wall times measured during the episodes, with the workers sharing the machine. "
            "Compute / episode: all decision time of an episode, plans and replans included (the "
            "oracle and the paper-mode planner plan the whole mission inside their first "
            "decision, so their decision max is that plan). Replan p50: the median per-episode "
            "median replanning time of the planners. Training steps and wall time (mean over "
            "the training seeds) from the models' manifest; model spread: the standard "
            "deviation over training seeds of each model's mean cost on these episodes.",
        ),
        ("table", header, rows),
    ]


def model_spread(model_results: Sequence[EpisodeResult], labels: Sequence[str]) -> float:
    """Standard deviation over models of each model's mean cost (dB)."""
    means = [np.mean([r.mean_cost for r in model_results if r.agent == lab]) for lab in labels]
    return float(np.std(means, ddof=1)) if len(means) > 1 else float("nan")
