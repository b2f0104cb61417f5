"""``bot compare``: the experiment file, RL aggregation and a complete quick report."""

from __future__ import annotations

import dataclasses
import fnmatch
import json
import re
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
from helpers import ROOT

from agents.cli import main
from agents.experiments.compare import aggregate_models, learning_curve
from agents.experiments.evaluation import EpisodeResult
from agents.experiments.experiment import load_experiment
from agents.experiments.manifest import rl_specs
from agents.experiments.outputs import EPISODES_FILE, OUTPUT_PATTERNS, RUN_FILE, read_episodes
from bot_env.validation import ConfigError


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "exp.yaml"
    path.write_text(text)
    return path


def test_shipped_experiment_loads_with_all_agents_and_rl():
    config = load_experiment("paper")
    assert len(config.envs) == 5 and "oracle" in config.labels and "mdp" in config.labels
    assert config.envs[-1] == "bot_env/Scenario5-v0"
    assert set(config.rl_algos) == {"ppo", "dqn", "maskable_ppo", "maskable_ppo_planner"}
    assert config.rl_models == Path("models")
    assert config.episodes >= 100 and config.quick_episodes < config.episodes
    assert config.also_against == ("open_loop",)


def test_the_window_study_shares_the_headline_seeds_and_left_it():
    """mdp_window is a study (configs/experiments/window_study.yaml), not a headline row; its
    common rows are the headline's episodes (same seeds, same specs)."""
    paper, study = load_experiment("paper"), load_experiment("window_study")
    assert "mdp_window" not in paper.labels and "mdp_paper" in paper.labels
    assert "mdp_window" in study.labels and study.rl_algos == ()
    assert (study.seed, study.episodes, study.envs) == (paper.seed, paper.episodes, paper.envs)
    shared = set(study.labels) - {"mdp_window"}
    assert shared <= set(paper.labels)
    specs = dict(zip(paper.labels, paper.agents, strict=True))
    for label, spec in zip(study.labels, study.agents, strict=True):
        if label in shared:
            assert spec == specs[label], label


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("envs: all\nagents: [mdp]\nseed: 0\nepisodes: 3\nbogus: 1\n", "unknown key"),
        ("envs: [bot_env/Nope-v0]\nagents: [mdp]\nseed: 0\nepisodes: 3\n", "experiment.envs"),
        ("envs: all\nagents: [mdp, alphago]\nseed: 0\nepisodes: 3\n", "experiment.agents"),
        ("envs: all\nagents: [mdp, oracle]\nseed: 0\nepisodes: 0\n", "experiment.episodes"),
        *(
            (
                f"envs: all\nagents: [mdp, oracle]\nseed: 0\nepisodes: 3\nmedia: {{colors: {c}}}\n",
                "experiment.media.colors",
            )
            for c in ("1", "256", "2.5", "true")
        ),
        ("envs: all\nagents: [greedy, oracle]\nseed: 0\nepisodes: 3\n", "experiment.reference"),
        *(
            (
                f"envs: all\nagents: [mdp, greedy, oracle]\nseed: 0\nepisodes: 3\n"
                f"also_against: {a}\n",
                "experiment.also_against",
            )
            for a in ("[ce_mpc]", "[mdp]", "greedy")
        ),
        (
            "envs: all\nagents: [mdp, oracle]\nseed: 0\nepisodes: 3\nrl: {algos: [sac]}\n",
            "experiment.rl.algos",
        ),
        (
            "envs: all\nagents: [mdp, oracle]\nseed: 0\nepisodes: 3\nrl: {algos: [ppo]}\n",
            "without `models`",
        ),
        ("envs: all\nagents: [mdp, greedy]\nseed: 0\nepisodes: 3\n", "includes 'oracle'"),
        ("envs: all\nagents: [mdp, oracle, mdp]\nseed: 0\nepisodes: 3\n", "repeated"),
        (
            "envs: [bot_env/Scenario1-v0, bot_env/Scenario1-v0]\nagents: [mdp, oracle]\n"
            "seed: 0\nepisodes: 3\n",
            "repeated",
        ),
    ],
)
def test_bad_experiment_is_a_clear_error(tmp_path, text, field):
    with pytest.raises(ConfigError, match=re.escape(field)):
        load_experiment(_write(tmp_path, text))


def test_missing_experiment_and_missing_models_are_clear_errors(tmp_path):
    with pytest.raises(ConfigError, match="config: got"):
        load_experiment(tmp_path / "nope.yaml")
    with pytest.raises(ConfigError, match=r"rl\.models"):
        rl_specs(tmp_path, ["ppo"], "bot_env/Scenario1-v0")


def test_rl_specs_cover_the_committed_models():
    specs = rl_specs(ROOT / "models", ["ppo", "maskable_ppo"], "bot_env/Scenario3-v0")
    for algo, models in specs.items():
        assert [m["train_seed"] for m in models] == [0, 1, 2]
        for m in models:
            assert Path(m["spec"].split(":", 1)[1]).exists()
            assert Path(m["curve"]).exists()
            assert m["spec"].startswith(f"{algo}:")


def test_aggregate_models_averages_each_episode_over_the_models():
    def result(agent, seed, cost):
        return EpisodeResult(
            "e", agent, seed, 10, cost, 1.0, 0.0, float("nan"), 0.001, 0.002, 0, 0, 0, 0, 0
        )

    results = [result("ppo[0]", 1, 70.0), result("ppo[1]", 1, 74.0), result("ppo[0]", 2, 60.0)]
    results.append(result("mdp", 1, 1.0))
    out = aggregate_models(results, "ppo", ["ppo[0]", "ppo[1]"])
    assert [(r.agent, r.seed, r.mean_cost) for r in out] == [("ppo", 1, 72.0), ("ppo", 2, 60.0)]


def test_learning_curve_converts_returns_to_cost_per_step(tmp_path):
    path = tmp_path / "curve.csv"
    path.write_text("timesteps,mean_reward,std_reward\n100,-30.0,1\n200,-20.0,1\n")
    steps, cost = learning_curve(path, reward_scale=0.01, steps_per_episode=40)
    assert list(steps) == [100, 200]
    assert cost == pytest.approx([75.0, 50.0])


@pytest.mark.filterwarnings("ignore:BOTEnv. action .* is infeasible")  # unmasked RL policies
def test_bot_compare_quick_writes_a_complete_report(tmp_path, capsys):
    """A user experiment file (the shipped one with sparser animation frames) on one
    scenario, through the CLI."""
    text = (ROOT / "configs" / "experiments" / "paper.yaml").read_text()
    text = (
        text.replace("every: 2 ", "every: 8 ")
        .replace("colors: 32 ", "colors: 12 ")
        .replace("models: models", f"models: {ROOT}/models")
    )
    assert "every: 8" in text and "colors: 12" in text
    out = tmp_path / "cmp"
    code = main(
        [
            "compare",
            "--config",
            str(_write(tmp_path, text)),
            "--quick",
            "--env",
            "bot_env/Scenario1-v0",
            "--episodes",
            "2",
            "--workers",
            "1",
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    assert code == 0
    printed = capsys.readouterr().out
    assert "regret against the oracle" in printed
    report = (out / "report.md").read_text()
    html = (out / "report.html").read_text()
    config = load_experiment("paper")
    assert f"experiment `{tmp_path / 'exp.yaml'}`" in report
    for agent in list(config.labels) + list(config.rl_algos):
        assert re.search(rf"\| {re.escape(agent)} +\|", report), agent  # tabulate pads
        assert f"<td>{agent}</td>" in html, agent
    for section in ("Fairness", "Compute", "p (Wilcoxon)", "training steps"):
        assert section in report
    images = re.findall(r"\]\(([^)]+)\)", report)
    kinds = {Path(i).suffix for i in images}
    assert {".png", ".gif"} <= kinds
    for name in images:
        assert (out / name).stat().st_size > 1000, name
    assert any(i.startswith("learning_") for i in images)
    gif = next(out / i for i in images if i.endswith(".gif"))
    frames = iio.imread(gif, index=None)[..., :3]
    assert len(np.unique(frames.reshape(-1, 3), axis=0)) <= 12  # media.colors
    rows = json.loads((out / "summary.json").read_text())
    agents = {r["agent"] for r in rows}
    assert agents == set(config.labels) | set(config.rl_algos)
    oracle = next(r for r in rows if r["agent"] == "oracle")
    assert all(r["cost"] >= oracle["cost"] - 1e-9 for r in rows)
    for baseline in config.also_against:  # every other agent paired against it, in a table
        assert f"Paired against `{baseline}`" in report
        assert all(f"vs_{baseline}" in r for r in rows if r["agent"] not in (baseline, "oracle"))
    episodes = json.loads((out / "episodes_rl_models.json").read_text())
    assert len(episodes) == 2 * 3 * len(config.rl_algos)  # 2 episodes x 3 models x algos
    journal = (out / EPISODES_FILE).read_text().splitlines()
    assert len(journal) == len(json.loads((out / "episodes.json").read_text())) - 2 * len(
        config.rl_algos
    ) + len(episodes)  # every episode run, RL models one by one (episodes.json: their mean)
    # --overwrite deletes what a run wrote: it must know every file (else it would stay stale)
    unknown = [
        p.name
        for p in out.iterdir()
        if not any(fnmatch.fnmatchcase(p.name, pattern) for pattern in OUTPUT_PATTERNS)
    ]
    assert unknown == []


@pytest.mark.parametrize(
    ("flag", "value", "message"), [("--workers", "0", "workers"), ("--episodes", "0", "episodes")]
)
def test_bot_compare_bad_counts_are_clear_errors(tmp_path, capsys, flag, value, message):
    code = main(
        ["compare", "--env", "bot_env/Scenario1-v0", "--no-rl", flag, value, "--out", str(tmp_path)]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert f"{message}: got 0" in err and "allowed" in err


def test_fairness_text_checks_the_seed_ranges():
    from agents.experiments.report_sections import fairness_text

    config = load_experiment("paper")
    info = {"bot_env/Scenario1-v0": rl_specs(ROOT / "models", ["ppo"], "bot_env/Scenario1-v0")}
    assert "disjoint" in fairness_text(config, info, 100)
    clash = dataclasses.replace(config, seed=3)  # training envs of seed 0 reset with 0..7
    assert "Warning" in fairness_text(clash, info, 10)


def test_episode_figures_draw_the_oracle_beside_the_media_agent(tmp_path, monkeypatch):
    """The report's figure jobs get the oracle's record of the same episode as reference."""
    from agents.experiments import compare as compare_module

    path = _write(
        tmp_path,
        "envs: [bot_env/Scenario1-v0]\nagents: [greedy, oracle]\nseed: 0\nepisodes: 2\n"
        "reference: greedy\nmedia: {agent: greedy, seed: 1, animations: false}\n",
    )
    config = load_experiment(path)
    folder = compare_module.open_run_folder(tmp_path / "out")
    folder.start({"test": "figure references"})
    evaluation = compare_module._evaluate(
        config,
        {"bot_env/Scenario1-v0": list(zip(config.labels, config.agents, strict=True))},
        2,
        compare_module.ParallelSettings(1, "local", None, False),
        folder,
        {},
    )
    records = evaluation.records
    assert set(records) == {("bot_env/Scenario1-v0", a, 1) for a in ("greedy", "oracle")}
    jobs: list = []

    def fake_run_jobs(fn, js, **_):
        jobs.extend(js)
        return [{"files": {}, "stem": "x", "mean_cost": 0.0} for _ in js]

    monkeypatch.setattr(compare_module, "run_jobs", fake_run_jobs)
    compare_module._draw_media(
        config,
        evaluation,
        False,
        compare_module.ParallelSettings(1, "local", None, False),
        tmp_path,
    )
    ((record, _, _, _, _, _, label, reference),) = jobs
    assert label == "greedy" and reference is records[("bot_env/Scenario1-v0", "oracle", 1)]
    assert record is records[("bot_env/Scenario1-v0", "greedy", 1)]
    assert not np.array_equal(record.cost, reference.cost)  # two different agents' episodes


def test_bot_compare_reuse_runs_only_the_pairs_that_changed(tmp_path, capsys):
    """``--reuse``: a pair with the same spec comes from the earlier run as it was (its
    measured times too); one whose spec changed under its label, and a new one, run."""
    base = (
        "envs: [bot_env/Scenario1-v0]\nseed: 0\nepisodes: 2\nreference: greedy\n"
        "media: {agent: greedy, seed: 0, animations: false}\nagents: [greedy, oracle, "
    )
    first = _write(tmp_path, base + "{name: rollout, base: best_fixed_depth, label: la}]\n")
    argv = ["compare", "--no-rl", "--no-progress", "--workers", "1", "--config"]
    assert main([*argv, str(first), "--out", str(tmp_path / "a")]) == 0
    second = _write(tmp_path, base + "{name: rollout, base: open_loop, label: la}, no_control]\n")
    out = tmp_path / "b"
    assert main([*argv, str(second), "--out", str(out), "--reuse", str(tmp_path / "a")]) == 0
    a, b = (read_episodes(p / EPISODES_FILE) for p in (tmp_path / "a", out))
    assert len(b) == 8 and {k[1] for k in b} == {"greedy", "oracle", "la", "no_control"}
    for key in b:
        same = key in a and json.dumps(dataclasses.asdict(b[key])) == json.dumps(
            dataclasses.asdict(a[key])
        )
        assert same == (key[1] in ("greedy", "oracle")), key  # reused bit for bit, or run
    s1_la = ("bot_env/Scenario1-v0", "la", 1)
    assert b[s1_la].mean_cost != a[s1_la].mean_cost  # another base policy under that label
    (record,) = json.loads((out / RUN_FILE).read_text())["reused"]
    assert record["pairs"] == {"bot_env/Scenario1-v0": ["greedy", "oracle"]}
    assert record["episodes"] == 4 and len(record["checked"]) == 2  # the first of each pair
    report = (out / "report.md").read_text()
    assert "4 episodes of 2 of the 4 (scenario, agent) pairs" in report
    assert "copied into" in capsys.readouterr().out
    # resumed without --reuse: nothing to run, and the account stays in the report
    assert main([*argv, str(second), "--out", str(out), "--resume"]) == 0
    assert read_episodes(out / EPISODES_FILE).keys() == b.keys()
    assert "4 episodes of 2 of the 4" in (out / "report.md").read_text()
    # an earlier run that this code would not reproduce (here: an edited result) is refused
    journal = tmp_path / "a" / EPISODES_FILE
    lines = journal.read_text().splitlines()
    first_greedy = next(i for i, line in enumerate(lines) if '"agent": "greedy"' in line)
    edited = json.loads(lines[first_greedy])
    edited["mean_cost"] += 0.5
    lines[first_greedy] = json.dumps(edited)
    journal.write_text("\n".join(lines) + "\n")
    capsys.readouterr()
    assert (
        main([*argv, str(second), "--out", str(tmp_path / "c"), "--reuse", str(tmp_path / "a")])
        == 2
    )
    err = capsys.readouterr().err
    assert "reuse:" in err and "greedy on bot_env/Scenario1-v0" in err and "mean_cost" in err
    assert not (tmp_path / "c").exists()  # refused before anything was written
