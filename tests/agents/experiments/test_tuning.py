"""Hyperparameter tuning (agents/experiments/tuning.py, scripts/tune_rl.py).

A tiny study and its record, resuming, pruning, bad options, the validity of the sampled
hyperparameters and the held-out evaluation against plain BOTEnv episodes.
"""

import csv
import importlib.util
import inspect
import json
from dataclasses import replace

import gymnasium as gym
import numpy as np
import optuna
import pytest
from helpers import ROOT, tiny_study

import bot_env  # noqa: F401
from agents.experiments.tuning import run_study
from agents.experiments.tuning_config import StudyConfig
from agents.experiments.tuning_space import TUNABLE_ALGOS, hyperparameters, sample, search_space
from agents.experiments.tuning_trial import HeldOutEvaluation, objective
from agents.rl.algorithms import algo_class
from agents.rl.hyperparameters import load_hyperparameters, policy_kwargs, split_run_settings
from bot_env.validation import ConfigError

ENV = "bot_env/Scenario1-v0"
SHORT = {"horizon_steps": 5}  # 5 decisions per episode: fast evaluations


def tiny(out, **changes) -> StudyConfig:
    """Two MaskablePPO trials of 2048 steps on 8 envs, 3 held-out episodes (helpers)."""
    return tiny_study(out, **changes)


def read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """The tiny study, then resumed with a budget of 3 trials; returns (cfg, rows before)."""
    out = tmp_path_factory.mktemp("tuning")
    cfg = tiny(out)
    run_study(cfg, command="first")
    before = read_csv(cfg.study_dir / "trials.csv")
    run_study(replace(cfg, trials=3), command="second")
    return cfg, before


def test_study_writes_its_record(study):
    cfg, before = study
    folder = cfg.study_dir
    assert folder == cfg.out / "maskable_ppo" / "bot_env_Scenario1-v0" / "0"
    assert (folder / "study.db").exists()
    assert len(before) == 2
    for row in before:
        assert row["state"] in ("COMPLETE", "PRUNED")
        assert float(row["wall_time_s"]) > 0 and int(row["steps"]) >= 1024
        assert float(row["cost@1024"]) > 0 and json.loads(row["params"])
        assert int(row["batch_size"]) > 0 and row["net_arch"] in ("64x64", "256x256")
    info = json.loads((folder / "study.json").read_text())
    assert info["budget"]["timesteps_per_trial"] == 2048 and info["budget"]["eval_episodes"] == 3
    assert info["budget"]["eval_points"] == [1024, 2048]
    assert info["seeds"]["training"] == [0, 7]
    assert info["seeds"]["evaluation"] == [1_000_000, 1_000_002]
    assert info["sampler"]["name"] == "TPESampler" and info["pruner"]["name"] == "MedianPruner"
    assert info["versions"]["optuna"] == optuna.__version__
    assert "learning_rate" in info["search_space"]
    assert [s["command"] for s in info["sessions"]] == ["first", "second"]
    assert all(s["wall_time_s"] > 0 for s in info["sessions"])


def test_best_yaml_loads_back(study):
    cfg, _ = study
    folder = cfg.study_dir
    rows = read_csv(folder / "trials.csv")
    complete = [r for r in rows if r["state"] == "COMPLETE"]
    best = min(complete, key=lambda r: float(r["value"]))
    params = load_hyperparameters("maskable_ppo", ENV, folder / "best.yaml")
    settings, algo_params = split_run_settings("maskable_ppo", params)
    assert settings.vec == "native" and settings.n_envs == 8
    assert algo_params["batch_size"] == int(best["batch_size"])
    assert algo_params["learning_rate"] == pytest.approx(float(best["learning_rate"]))
    assert json.loads((folder / "study.json").read_text())["best"]["number"] == int(best["number"])
    policy_kwargs(algo_params["policy_kwargs"])  # activation by name


def test_resuming_adds_trials(study):
    cfg, before = study
    after = read_csv(cfg.study_dir / "trials.csv")
    assert [r["number"] for r in after] == ["0", "1", "2"]
    for old, new in zip(before, after, strict=False):  # the first two are kept as they were
        assert (old["params"], old["value"]) == (new["params"], new["value"])
    assert after[2]["params"] not in (after[0]["params"], after[1]["params"])


def test_resuming_with_other_settings_is_an_error(study):
    cfg, _ = study
    with pytest.raises(ConfigError, match="--timesteps: got 4096"):
        run_study(replace(cfg, timesteps=4096, eval_every=2048))
    assert run_study(cfg).trials[-1].number == 2  # the budget is met: nothing runs


def test_a_study_is_deterministic(study, tmp_path):
    cfg, before = study
    run_study(replace(cfg, out=tmp_path, trials=1))
    again = read_csv(replace(cfg, out=tmp_path).study_dir / "trials.csv")
    assert (again[0]["params"], again[0]["value"]) == (before[0]["params"], before[0]["value"])


def test_another_studys_best_trial_is_tried_first(study, tmp_path):
    cfg, _ = study
    source = read_csv(cfg.study_dir / "trials.csv")
    best = min((r for r in source if r["state"] == "COMPLETE"), key=lambda r: float(r["value"]))
    other = replace(cfg, out=tmp_path, seed=1, trials=1, enqueue_best_of=(cfg.study_dir,))
    run_study(other)
    run_study(replace(other, trials=2))  # resumed with the same option: not enqueued again
    rows = read_csv(other.study_dir / "trials.csv")
    assert rows[0]["params"] == best["params"]
    assert rows[0]["enqueued_from"] == (
        f"maskable_ppo:{ENV}:seed0 trial {best['number']} ({float(best['value']):.3f} dB/step)"
    )
    assert rows[1]["params"] != best["params"] and rows[1]["enqueued_from"] == ""
    with pytest.raises(ConfigError, match="--enqueue-best-of: got"):
        run_study(replace(other, out=tmp_path / "x", enqueue_best_of=(tmp_path / "none",)))
    ppo = replace(cfg, algo="ppo", out=tmp_path / "p", trials=1, enqueue_best_of=(cfg.study_dir,))
    run_study(ppo)  # PPO's space has MaskablePPO's names: the values fit, so they are tried
    wider = replace(ppo, algo="dqn", out=tmp_path / "d")
    with pytest.raises(ConfigError, match="a study of dqn with this search space"):
        run_study(wider)


def test_an_enqueued_trial_that_failed_is_enqueued_again(study):
    from agents.experiments.tuning import enqueue_best_of

    cfg, _ = study
    target = optuna.create_study(direction="minimize")  # in memory
    waiting = optuna.trial.TrialState.WAITING
    enqueue_best_of(target, cfg, cfg.study_dir)
    enqueue_best_of(target, cfg, cfg.study_dir)  # waiting already: not twice
    assert [t.state for t in target.trials] == [waiting]
    trial = target.ask()  # the enqueued values; then its session dies
    target.tell(trial, state=optuna.trial.TrialState.FAIL)
    enqueue_best_of(target, cfg, cfg.study_dir)
    states = [t.state for t in target.trials]
    assert states == [optuna.trial.TrialState.FAIL, waiting]
    assert target.trials[1].params == target.trials[0].params


def test_pruning_stops_a_trial_early(tmp_path):
    cfg = tiny(tmp_path).checked()
    pruned = optuna.create_study(pruner=optuna.pruners.ThresholdPruner(upper=0.0))
    pruned.optimize(lambda t: objective(t, cfg, {}), n_trials=1)
    trial = pruned.trials[0]
    assert trial.state == optuna.trial.TrialState.PRUNED
    assert list(trial.intermediate_values) == [1024]
    assert trial.user_attrs["steps"] < cfg.timesteps


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"algo": "a2c"}, "--algo: got 'a2c'"),
        ({"env_id": "bot_env/Scenario9-v0"}, "--env: got"),
        ({"trials": 0}, "--trials: got 0"),
        ({"timesteps": 500}, "--timesteps: got 500"),
        ({"n_envs": 48}, "--n-envs: got 48; allowed: a power of two"),
        ({"eval_episodes": 0}, "--eval-episodes: got 0"),
        ({"eval_every": 4096}, "--eval-every: got 4096"),
        ({"seed": 4995}, "--seed: got 4995; allowed: .*5000-5099"),
        ({"pruner": "hyperband"}, "--pruner: got 'hyperband'"),
        ({"pruner_warmup_steps": -1}, "--warmup-steps: got -1"),
        ({"workers": 0}, "--workers: got 0"),
        ({"config_path": "/no/such.yaml"}, "--config: got"),
    ],
)
def test_bad_options_are_clear_errors(tmp_path, changes, message):
    with pytest.raises(ConfigError, match=message):
        tiny(tmp_path, **changes).checked()


def test_script_reports_bad_input_with_exit_code_2(tmp_path, capsys):
    spec = importlib.util.spec_from_file_location("tune_rl", ROOT / "scripts" / "tune_rl.py")
    assert spec is not None and spec.loader is not None
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    argv = ["--algo", "ppo", "--env", ENV, "--trials", "2", "--timesteps", "2048"]
    assert script.main([*argv, "--n-envs", "48", "--out", str(tmp_path)]) == 2
    assert "--n-envs: got 48" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())  # nothing written


@pytest.mark.parametrize("algo", TUNABLE_ALGOS)
@pytest.mark.parametrize(("n_envs", "timesteps"), [(1, 300_000), (8, 2048), (64, 300_000)])
def test_sampled_hyperparameters_are_valid(algo, n_envs, timesteps):
    space = search_space(algo, timesteps)
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=1))
    base = load_hyperparameters(algo, ENV)
    signature = inspect.signature(algo_class(algo))
    for _ in range(25):
        trial = study.ask()
        entry = hyperparameters(algo, sample(trial, space), n_envs, base)
        settings, params = split_run_settings(algo, entry)
        assert settings.vec == "native" and settings.n_envs == n_envs
        assert 0.9 <= params["gamma"] <= 0.999
        pk = policy_kwargs(params.pop("policy_kwargs"))
        signature.bind("MlpPolicy", None, policy_kwargs=pk, **params)  # every key is an argument
        if algo == "dqn":
            assert params["gradient_steps"] >= 1 and params["learning_starts"] <= timesteps // 4
        else:
            rollout = params["n_steps"] * n_envs
            assert 1024 <= rollout <= min(8192, timesteps) and params["n_steps"] >= 8
            assert rollout % params["batch_size"] == 0
        study.tell(trial, 1.0)


def test_held_out_evaluation_equals_botenv_episodes():
    """The vector-env evaluation scores what N BOTEnv episodes with the same seeds and the
    same (deterministic, normalized) policy score."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from agents.rl.training_models import make_model

    cfg = tiny("unused").checked()
    entry = hyperparameters("ppo", {**_ppo_point(), "net_arch": "small"}, 8, {})
    settings, params = split_run_settings("ppo", entry)
    pk = policy_kwargs(params.pop("policy_kwargs"))
    venv = VecNormalize(DummyVecEnv([lambda: gym.make(ENV, **SHORT)]), gamma=params["gamma"])
    venv.obs_rms.mean[:] = 0.3  # some statistics, as after training
    venv.obs_rms.var[:] = 2.0
    model = make_model("ppo", venv, 0, settings, params, pk)
    value = HeldOutEvaluation(ENV, SHORT, cfg.eval_seeds, masked=False)(model)
    costs = []
    for seed in cfg.eval_seeds:
        env = gym.make(ENV, **SHORT)
        obs, _ = env.reset(seed=seed)
        done, total, steps = False, 0.0, 0
        while not done:
            action, _ = model.predict(venv.normalize_obs(obs[None]), deterministic=True)
            obs, _, terminated, truncated, info = env.step(int(action[0]))
            total, steps, done = total + info["cost"], steps + 1, terminated or truncated
        costs.append(total / steps)
    assert value == pytest.approx(float(np.mean(costs)), rel=1e-12)


def _ppo_point() -> dict:
    return {
        "learning_rate": 3e-4,
        "one_minus_gamma": 0.01,
        "activation_fn": "tanh",
        "rollout_pow": 10,
        "batch_size_pow": 6,
        "n_epochs": 3,
        "one_minus_gae_lambda": 0.05,
        "ent_coef": 1e-3,
        "clip_range": 0.2,
        "max_grad_norm": 0.5,
    }
