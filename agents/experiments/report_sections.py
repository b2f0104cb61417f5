"""The sections of the comparison report, as :mod:`agents.experiments.report` blocks.

Each function turns summary rows (:func:`agents.experiments.statistics.summarize`) and the
experiment's settings into blocks: header, summary, one section per scenario, compute, fairness.
"""

from __future__ import annotations

import os
import platform
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.experiments.convergence import TailTrend
from agents.experiments.experiment import ExperimentConfig
from agents.experiments.manifest import seed_overlaps, training_seed_ranges
from agents.experiments.outputs import sessions_sentence
from agents.experiments.report import Block
from agents.experiments.reuse import reuse_sentence
from agents.experiments.statistics import fmt_ci, iqm_text
from agents.registry import ORACLE_AGENT, PRESENT_STATE_AGENT
from agents.rl.algorithms import library_versions
from bot_env.paths import config_dir
from bot_env.scenario import Scenario, describe_scenario


def _p(x: float | None) -> str:
    return "–" if x is None or not np.isfinite(x) else f"{x:.2g}"


def report_order(agent_order: Sequence[str], reference: str) -> list[str]:
    """The labels of ``agent_order`` in the report's row (and bar) order, each once.

    The oracle (the bound), the known-present-state reference, then ``reference``, then the
    others in ``agent_order`` (the experiment file's: classical, then RL); the first three only
    if they are in ``agent_order``.
    """
    seen: list[str] = []
    for a in (ORACLE_AGENT, PRESENT_STATE_AGENT, reference, *agent_order):
        if a in agent_order and a not in seen:
            seen.append(a)
    return seen


def header_blocks(
    config: ExperimentConfig,
    command: str,
    n_episodes: int,
    workers: int,
    backend: str,
    elapsed: float,
    reused: Sequence[dict[str, Any]] = (),
    n_pairs: int = 0,
    sessions: Sequence[dict[str, Any]] | None = None,
) -> list[Block]:
    """The report's title, command, settings, sessions and reuse (``run.json``) and how to read it.

    ``sessions``: the run's sessions (:meth:`RunFolder.sessions`), told as one run or a resumed
    one; None (a report redrawn from a folder of before sessions were recorded): ``elapsed``.
    """
    versions = ", ".join(f"{k} {v}" for k, v in library_versions().items())
    source = Path(config.source)
    root = config_dir().parent.resolve()
    if source.is_absolute() and source.is_relative_to(root):
        source = source.relative_to(root)  # the report reads the same on any machine
    sentence = reuse_sentence(reused, n_pairs)
    run_time = f"{elapsed:.0f} s" if sessions is None else sessions_sentence(sessions, elapsed)
    return [
        ("h1", "bot_env: planner against classical and learned baselines"),
        (
            "p",
            f"Command: `{command}` (experiment `{source}`); {n_episodes} episodes per "
            f"(scenario, agent), seeds {config.seed}–{config.seed + n_episodes - 1}; {workers} "
            f"worker(s), backend {backend}; {run_time} on {os.cpu_count()} CPU(s), "
            f"{platform.processor() or platform.machine()}"
            f"{'' if reused else '; no episodes reused from other runs'}. Versions: {versions}.",
        ),
        *([("p", sentence)] if sentence else []),
        (
            "p",
            "Cost: the mean stage cost over the controlled steps, in dB (lower is better). "
            "Mean ± 95% Student-t CI over episodes; regret and Δ are paired over the same "
            "episodes; p-values from a paired t-test and a Wilcoxon signed-rank test against "
            f"`{config.reference}`, uncorrected, and the t-test's p-values adjusted for the "
            "number of comparisons in each scenario (Benjamini-Hochberg, `p (t, BH)`; the "
            "Wilcoxon test cannot reach p < 0.05 with fewer than 6 episodes). IQM [95% CI]: the "
            "interquartile mean (the mean of the middle 50% of the episodes) of the per-episode "
            "cost and regret with a 95% percentile interval from a stratified bootstrap over "
            "the episodes (Agarwal et al., NeurIPS 2021, as the `rliable` library computes "
            "them), per scenario: no aggregate over scenarios, whose regrets differ in scale "
            "and meaning. The tail: p95 and worst of the per-episode regret against the "
            "oracle.",
        ),
    ]


def summary_blocks(
    config: ExperimentConfig, by_env: dict[str, dict[str, dict]], agent_order: Sequence[str]
) -> list[Block]:
    """The regret table of every agent in every scenario."""
    header = ["agent"] + [e.split("/")[-1] for e in config.envs]
    rows = []
    for a in report_order(agent_order, config.reference):
        cells = [f"**{a}**" if a == config.reference else a]
        for e in config.envs:
            r = by_env[e].get(a)
            if r is None:
                cells.append("–")
            elif a == ORACLE_AGENT:
                cells.append(f"{r['cost']:.2f} dB")
            else:
                cells.append(fmt_ci(r.get("regret"), r.get("regret_ci"), 3, sign=True))
        rows.append(cells)
    return [
        ("h2", "Summary: regret against the oracle (dB per step)"),
        (
            "p",
            "The oracle row is its mean cost; the others are paired regrets (agent − oracle) "
            "with 95% CIs. Rows: the oracle first (the bound), then the reference "
            f"`{config.reference}`, then the other agents in the experiment file's order "
            "(classical, then RL).",
        ),
        ("table", header, rows),
        *decomposition_blocks(config, by_env),
    ]


def decomposition_blocks(
    config: ExperimentConfig, by_env: dict[str, dict[str, dict]]
) -> list[Block]:
    """The reference's regret split by the known-present-state reference (if it ran).

    Per scenario: the reference's regret against the oracle = the price of the unknown future
    (``mdp_present`` − oracle) + the price of the estimate (reference − ``mdp_present``), each
    paired over the common episodes with its 95% CI. Nothing if ``mdp_present`` did not run.
    """
    ref = config.reference
    rows = []
    for e in config.envs:
        env_rows = by_env.get(e, {})
        present, agent = env_rows.get(PRESENT_STATE_AGENT), env_rows.get(ref)
        if present is None or agent is None:
            continue
        rows.append(
            [
                e.split("/")[-1],
                fmt_ci(agent.get("regret"), agent.get("regret_ci"), 3, sign=True),
                fmt_ci(present.get("regret"), present.get("regret_ci"), 3, sign=True),
                fmt_ci(agent.get("vs_present"), agent.get("vs_present_ci"), 3, sign=True),
            ]
        )
    if not rows:
        return []
    header = [
        "scenario",
        f"regret of `{ref}`",
        f"price of the unknown future (`{PRESENT_STATE_AGENT}` − oracle)",
        f"price of the estimate (`{ref}` − `{PRESENT_STATE_AGENT}`)",
    ]
    return [
        ("h3", "Regret decomposition"),
        (
            "p",
            f"`{PRESENT_STATE_AGENT}` is the planner given the true present target state at "
            "each decision (privileged, like the oracle: it knows the present, not the future). "
            f"`{ref}`'s regret against the oracle splits into what knowing the present would "
            "not remove (the unknown future) and what the estimate costs; each part paired "
            "over the common episodes with its 95% CI (the two add up to the regret exactly "
            "episode by episode; their CIs do not add). In scenarios with a known state the "
            "second part is zero.",
        ),
        ("table", header, rows),
    ]


def scenario_table(
    env_rows: dict, agent_order: Sequence[str], reference: str
) -> tuple[list[str], list[list[str]]]:
    """Header and rows of one scenario's full table, in :func:`report_order`."""
    header = [
        "agent",
        "n",
        "mean cost (dB)",
        "cost IQM [95% CI]",
        "regret vs oracle",
        "regret IQM [95% CI]",
        f"Δ vs {reference}",
        "p (t)",
        "p (t, BH)",
        "p (Wilcoxon)",
        "p95 regret",
        "worst regret",
        "detect %",
        "counter-det %",
        "TMA RMSE (m)",
        "infeasible %",
    ]
    rows = []
    for a in report_order(agent_order, reference):
        r = env_rows.get(a)
        if r is None:
            continue
        rows.append(
            [
                a,
                str(r["episodes"]),
                fmt_ci(r["cost"], r["cost_ci"]),
                iqm_text(r, "cost", 2),
                fmt_ci(r.get("regret"), r.get("regret_ci"), 3),
                iqm_text(r, "regret", 3),
                fmt_ci(r.get("vs_reference"), r.get("vs_reference_ci"), 3, sign=True),
                _p(r.get("p_value")),
                _p(r.get("p_bh")),
                _p(r.get("p_wilcoxon")),
                fmt_ci(r.get("regret_p95"), None, 2),
                fmt_ci(r.get("regret_worst"), None, 2),
                f"{r['detection_pct']:.0f}",
                f"{r['counter_detection_pct']:.0f}",
                fmt_ci(r["tma_rmse_m"], None, 0),
                f"{r['infeasible_pct']:.1f}",
            ]
        )
    return header, rows


@dataclass(frozen=True)
class ScenarioSection:
    """What one scenario's section of the report draws from.

    Attributes
    ----------
    rows : dict
        Summary row per agent label.
    model_rows : list of dict
        Summary rows of the RL models, one per training seed (``algo[seed]``).
    specs, curves, trends : dict
        For each RL algorithm, its models (:func:`~agents.experiments.manifest.rl_specs`),
        learning curves (training steps, cost) and their trends (None for a short curve).
    media : dict
        File names of the episode figure and animation and the episode's mean cost.
    """

    env_id: str
    scenario: Scenario
    rows: dict[str, dict]
    model_rows: list[dict]
    specs: dict[str, list[dict]]
    curves: dict[str, list[tuple[np.ndarray, np.ndarray]]]
    media: dict[str, Any]
    trends: dict[str, list[TailTrend | None]] | None = None


def scenario_blocks(
    config: ExperimentConfig,
    section: ScenarioSection,
    agent_order: Sequence[str],
    n_episodes: int,
    out: Path,
) -> list[Block]:
    """One scenario's section: tables, regret chart, learning curves, episode media."""
    sc = section.scenario
    title = f"{section.env_id}: {sc.description}" if sc.description else section.env_id
    blocks: list[Block] = [
        ("h2", title),
        ("p", describe_scenario(sc)),
        ("table", *scenario_table(section.rows, agent_order, config.reference)),
    ]
    for baseline in config.also_against:
        blocks += _against_blocks(section, agent_order, config.reference, baseline)
    blocks += _model_table_blocks(section)
    blocks += _chart_blocks(config, section, agent_order, n_episodes, out)
    blocks += _media_blocks(config, section)
    return blocks


def _against_blocks(
    section: ScenarioSection, agent_order: Sequence[str], reference: str, baseline: str
) -> list[Block]:
    """Every agent (and RL model) paired against ``baseline`` (an ``also_against`` agent)."""
    header = ["agent", f"Δ vs {baseline}", "p (t)", "p (t, BH)"]
    if not any(f"vs_{baseline}" in r for r in section.rows.values()):
        return []  # the baseline did not run in this scenario
    models = [r for r in section.model_rows if r["env"] == section.env_id]
    ordered = [section.rows[a] for a in report_order(agent_order, reference) if a in section.rows]
    rows = [
        [
            r["agent"],
            fmt_ci(r.get(f"vs_{baseline}"), r.get(f"vs_{baseline}_ci"), 3, sign=True),
            _p(r.get(f"p_{baseline}")),
            _p(r.get(f"p_bh_{baseline}")),
        ]
        for r in ordered + models
        if r["agent"] not in (baseline, ORACLE_AGENT)
    ]
    return [
        (
            "p",
            f"Paired against `{baseline}` (agent − {baseline}, dB/step, 95% CI; negative: "
            f"better than {baseline}; the RL models one by one below their algorithm's row; "
            "Benjamini-Hochberg over the scenario's agents, and for the models over the "
            "models):",
        ),
        ("table", header, rows),
    ]


def _model_table_blocks(section: ScenarioSection) -> list[Block]:
    if not section.specs:
        return []
    steps = {m["label"]: m["timesteps"] for ms in section.specs.values() for m in ms}
    header = ["model", "training steps", "mean cost (dB)", "regret vs oracle", "infeasible %"]
    rows = [
        [
            r["agent"],
            f"{steps[r['agent']]:,}",
            fmt_ci(r["cost"], r["cost_ci"]),
            fmt_ci(r.get("regret"), r.get("regret_ci"), 3),
            f"{r['infeasible_pct']:.1f}",
        ]
        for r in section.model_rows
        if r["env"] == section.env_id
    ]
    return [
        ("p", "Each trained model separately (`algo[training seed]`), on the same episodes:"),
        ("table", header, rows),
    ]


def _chart_blocks(
    config: ExperimentConfig,
    section: ScenarioSection,
    agent_order: Sequence[str],
    n_episodes: int,
    out: Path,
) -> list[Block]:
    from agents.experiments.figures import learning_curve_figure, regret_figure, save_chart

    env_id, env_rows = section.env_id, section.rows
    short = env_id.split("/")[-1]
    bars = regret_figure(
        env_rows, report_order(agent_order, config.reference), env_id, config.labels
    )
    chart = save_chart(bars, out / f"regret_{short}.png")
    blocks: list[Block] = [
        (
            "img",
            chart.name,
            f"{env_id}: regret against the oracle (dB/step), mean ± "
            f"95% CI over {n_episodes} paired episodes (red: the planner; blue: RL).",
        )
    ]
    curves = section.curves
    if not any(curves.values()):
        return blocks
    levels = {
        a: env_rows[a]["cost"] for a in ("ce_mpc", config.reference, ORACLE_AGENT) if a in env_rows
    }
    finals = {
        algo: (max(m["timesteps"] for m in section.specs[algo]), env_rows[algo]["cost"])
        for algo in curves
        if algo in env_rows
    }
    figure = learning_curve_figure(curves, levels, env_id, finals, section.trends)
    lc = save_chart(figure, out / f"learning_{short}.png")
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
            "the two sets of episodes. Dashed: each run's least-squares trend over the "
            "last 30% of its training (over its own points for a continued run); the "
            "legend counts the runs that are flat by the convergence criterion (it "
            "improves by less than 0.1 dB there; docs/rl.md).",
        )
    )
    return blocks


def _media_blocks(config: ExperimentConfig, section: ScenarioSection) -> list[Block]:
    env_id, media = section.env_id, section.media
    blocks: list[Block] = [
        (
            "img",
            media["png"],
            f"{env_id}: one episode of `{config.media.agent}` "
            f"(seed {config.media.seed}), mean cost {media['mean_cost']:.2f} dB.",
        )
    ]
    if media["gif"]:
        blocks.append(
            (
                "img",
                media["gif"],
                f"{env_id}: the same episode, animated "
                f"({media['gif_kb']:.0f} KB): every panel of the figure above as the "
                "episode stood at each drawn time (tracks and TMA 2σ ellipses, depth over "
                "the cost at every depth, received cost, the carrier on every target's field).",
            )
        )
    return blocks


def compute_blocks(
    config: ExperimentConfig,
    by_env: dict[str, dict[str, dict]],
    rl_info: dict,
    agent_order: Sequence[str],
) -> list[Block]:
    """Compute per agent: decision and replanning times, training steps and wall time."""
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
        for a in report_order(agent_order, config.reference):
            r = by_env[e].get(a)
            if r is None:
                continue
            models = rl_info.get(e, {}).get(a, [])
            rows.append(
                [
                    e.split("/")[-1],
                    a,
                    f"{r['compute_per_episode_s']:.3f}",
                    fmt_ci(r["replan_p50_s"], None, 3),
                    f"{r['decision_p50_ms']:.2f}",
                    f"{r['decision_max_ms']:.1f}",
                    f"{models[0]['timesteps']:,}" if models else "–",
                    f"{np.mean([m['wall_time_s'] for m in models]):.0f}" if models else "–",
                    fmt_ci(r.get("model_spread"), None, 3) if models else "–",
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


def fairness_text(config: ExperimentConfig, rl_info: dict, n_episodes: int) -> str:
    """The fairness statement of the report, with the seed check computed, not assumed."""
    lo, hi = config.seed, config.seed + n_episodes - 1
    overlap = seed_overlaps(training_seed_ranges(rl_info), lo, hi)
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
