"""``bot train`` as an SB3 / rl-zoo3 user expects it (issue 14).

Runs never overwrite one another, a run's ``config.yaml`` trains the same model again, the
best model keeps the statistics it was selected with, a run continues from a saved model with
its statistics, an rl-zoo3 file trains, and a bad option fails in one line before any env is
built. Every run is tiny: PPO on scenario 1, 2 envs, rollouts of 256 steps.
"""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
import yaml

import bot_env  # noqa: F401
from agents.cli import main
from agents.registry import make_agent
from agents.rl.hyperparameters import load_hyperparameters
from agents.rl.training_callbacks import CURVE_FIELDS
from bot_env.paths import config_dir

S1 = "bot_env/Scenario1-v0"
RUNS = Path("ppo") / "bot_env_Scenario1-v0"
#: options of every run: 2 envs, evaluations at 384 and 768 steps (so the best model is never
#: the final one of a 1024-step run), 2 held-out episodes, quiet
TINY = [
    "--n-envs",
    "2",
    "--eval-freq",
    "384",
    "--eval-episodes",
    "2",
    "--no-progress",
    "--verbose",
    "0",
]
SMALL = ["--hyperparams", "n_steps:128", "batch_size:64", "policy_kwargs:dict(net_arch=[16])"]


def bot_train(out: Path, *argv: str) -> int:
    return main(["train", "--algo", "ppo", "--env", S1, "--out", str(out), *TINY, *argv])


def stats(path: Path):
    return pickle.loads(path.read_bytes())


def parameters(model_zip: Path) -> list[np.ndarray]:
    from stable_baselines3 import PPO

    return [p.detach().numpy() for p in PPO.load(str(model_zip), device="cpu").policy.parameters()]


def error_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0, err
    return err


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    """Three runs with seed 5: a first run, its config.yaml trained again, and its model
    continued for 512 steps."""
    out = tmp_path_factory.mktemp("runs")
    assert bot_train(out, "-n", "1000", "--seed", "5", "--save-freq", "512", *SMALL) == 0
    first = out / RUNS / "5"
    assert bot_train(out, "-n", "1000", "--seed", "5", "--config", str(first / "config.yaml")) == 0
    assert bot_train(out, "-i", str(first / "model.zip"), "-n", "512") == 0
    return {"first": first, "again": out / RUNS / "5_2", "continued": out / RUNS / "5_3"}


def test_a_run_writes_what_sb3_and_rl_zoo3_users_expect(runs):
    run = runs["first"]
    for name in (
        "model.zip",
        "vecnormalize.pkl",
        "best_model.zip",
        "best_model.vecnormalize.pkl",
        "rl_model_512_steps.zip",
        "rl_model_vecnormalize_512_steps.pkl",
        "evaluations.npz",
        "learning_curve.csv",
        "config.yaml",
        "run.json",
    ):
        assert (run / name).is_file(), name
    assert list((run / "tb").glob("PPO_1/events.out.tfevents.*"))  # TensorBoard: on by default
    info = json.loads((run / "run.json").read_text())
    assert info["finished"] and info["seed"] == 5 and info["n_envs"] == 2
    # 1000 steps asked, whole rollouts of 2 x 128 trained: the progress bar's total too
    assert (info["timesteps_requested"], info["timesteps"]) == (1000, 1024)


def test_the_learning_curve_has_the_cost_per_step(runs):
    with open(runs["first"] / "learning_curve.csv") as fh:
        header = fh.readline().strip().split(",")
    assert header == CURVE_FIELDS
    curve = np.genfromtxt(runs["first"] / "learning_curve.csv", delimiter=",", names=True)
    assert list(curve["timesteps"]) == [384, 768]
    # scenario 1: reward = -0.01 x cost per step, 40 steps per episode (SB3's Monitor rounds
    # an episode's reward to 6 decimals; the cost is the env's own)
    expected = -curve["mean_reward"] / (0.01 * 40)
    np.testing.assert_allclose(curve["mean_cost"], expected, rtol=1e-7)
    assert np.all(curve["std_cost"] >= 0)


def test_two_runs_with_the_same_seed_get_two_folders(runs):
    assert runs["again"].name == "5_2" and runs["continued"].name == "5_3"
    assert (runs["first"] / "model.zip").is_file()  # the first run is intact


def test_a_runs_config_yaml_trains_the_same_hyperparameters_again(runs):
    entries = [
        yaml.safe_load((runs[k] / "config.yaml").read_text())[S1] for k in ("first", "again")
    ]
    assert entries[0] == entries[1]
    assert entries[0]["n_steps"] == 128 and entries[0]["n_envs"] == 2
    assert entries[0]["policy_kwargs"] == "dict(net_arch=[16])"
    a, b = (parameters(runs[k] / "model.zip") for k in ("first", "again"))
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))  # the same model


def test_the_best_model_has_the_statistics_it_was_selected_with(runs):
    """Saved when best_model.zip is saved: they have seen the observations up to its step
    (VecNormalize counts 2 initial observations, then 2 per step of 2 envs)."""
    from stable_baselines3 import PPO

    run = runs["first"]
    curve = np.genfromtxt(run / "learning_curve.csv", delimiter=",", names=True)
    best_step = int(curve["timesteps"][int(np.argmax(curve["mean_reward"]))])
    assert PPO.load(str(run / "best_model.zip"), device="cpu").num_timesteps == best_step
    best = stats(run / "best_model.vecnormalize.pkl").obs_rms
    final = stats(run / "vecnormalize.pkl").obs_rms
    assert best.count == pytest.approx(1e-4 + 2 + best_step)
    assert final.count == pytest.approx(1e-4 + 2 + 1024)
    env = gym.make(S1)
    agent = make_agent(f"ppo:{run / 'best_model.zip'}", env)  # bot eval's loading
    np.testing.assert_array_equal(agent.normalizer.obs_rms.mean, best.mean)
    checkpoint = make_agent(f"ppo:{run / 'rl_model_512_steps.zip'}", env)
    assert checkpoint.normalizer.obs_rms.count == pytest.approx(1e-4 + 2 + 512)


def test_continuing_a_run_starts_from_its_model_and_statistics(runs):
    first, cont = runs["first"], runs["continued"]
    info = json.loads((cont / "run.json").read_text())
    assert info["trained_agent"] == str(first / "model.zip") and info["seed"] == 5
    assert (info["timesteps"], info["total_timesteps"]) == (512, 1536)
    before = stats(first / "vecnormalize.pkl").obs_rms.count
    assert stats(cont / "vecnormalize.pkl").obs_rms.count == pytest.approx(before + 2 + 512)
    entry = yaml.safe_load((cont / "config.yaml").read_text())[S1]
    assert entry["n_steps"] == 128  # the continued run's own hyperparameters
    curve = np.genfromtxt(cont / "learning_curve.csv", delimiter=",", names=True)
    assert np.all(np.atleast_1d(curve["timesteps"]) > 1024)  # its steps continue the count


ZOO_FILE = """\
default:
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
bot_env/Scenario1-v0:
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  n_envs: 2
  n_timesteps: !!float 256
  policy: 'MlpPolicy'
  n_steps: 64
  batch_size: 64
  learning_rate: lin_0.001
  policy_kwargs: "dict(activation_fn=nn.ReLU, net_arch=dict(pi=[16], vf=[16]))"
"""


def test_an_rl_zoo3_file_trains(tmp_path):
    config = tmp_path / "ppo.yml"
    config.write_text(ZOO_FILE)
    out = tmp_path / "runs"
    assert bot_train(out, "--config", str(config), "--tensorboard-log", "") == 0
    run = out / RUNS / "0"
    info = json.loads((run / "run.json").read_text())
    assert info["timesteps"] == 256  # its n_timesteps
    assert stats(run / "vecnormalize.pkl").norm_reward is False
    entry = yaml.safe_load((run / "config.yaml").read_text())[S1]
    assert entry["learning_rate"] == "lin_0.001"
    assert entry["normalize"] == "{'norm_obs': True, 'norm_reward': False}"
    assert not (run / "tb").exists()
    from stable_baselines3 import PPO

    model = PPO.load(str(run / "model.zip"), device="cpu")
    assert model.policy.activation_fn is torch.nn.ReLU


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--hyperparams", "n_step:128"], ["--hyperparams", "n_step", "n_steps", "ppo"]),
        (["--hyperparams", "learning_rate:fast"], ["--hyperparams", "learning_rate", "number"]),
        (["--hyperparams", "seed:3"], ["seed", "--seed"]),
        (["--hyperparams", "n_steps=128"], ["--hyperparams", "KEY:VALUE"]),
        (["--hyperparams", "policy_kwargs:dict(net_arch=os.getcwd())"], ["policy_kwargs"]),
        (["--env-kwargs", "horizon_stepz:5"], ["horizon_stepz"]),
        (["--tensorboard-log", "tb", "--vec-env", "gpu"], []),  # argparse: exit 2 too
        (["-i", "nowhere/model.zip"], ["trained-agent", "nowhere"]),
        (["--eval-episodes", "0"], ["eval-episodes", ">= 1"]),
    ],
)
def test_a_bad_option_is_one_line_exit_2_before_any_env(tmp_path, capsys, no_env, argv, words):
    out = tmp_path / "runs"
    try:
        code = bot_train(out, "-n", "64", *argv)
    except SystemExit as exit_:  # argparse's own errors
        code = exit_.code
    assert code == 2
    err = capsys.readouterr().err.strip()
    if words:
        assert err.count("\n") == 0, err
    for w in words:
        assert w in err, (w, err)
    assert not out.exists()  # nothing written


def test_no_n_timesteps_anywhere_is_an_error(tmp_path, capsys, no_env):
    config = tmp_path / "ppo.yaml"
    config.write_text(f"{S1}: {{n_steps: 64}}\n")
    assert bot_train(tmp_path / "runs", "--config", str(config)) == 2
    err = error_line(capsys)
    assert "n-timesteps" in err and "n_timesteps" in err and str(config) in err


def test_a_continued_dqn_refills_its_replay_buffer_before_updating(tmp_path):
    """SB3 saves no replay buffer: the continuation waits ``learning_starts`` new steps."""
    from stable_baselines3 import DQN

    from agents.rl.train import train

    small = {
        "n_envs": 2,
        "vec": "native",
        "learning_starts": 200,
        "buffer_size": 2000,
        "train_freq": 1,
        "gradient_steps": 1,
        "eval_freq": -1,
        "policy_kwargs": "dict(net_arch=[8])",
    }
    first = train(
        "dqn", S1, 400, 0, tmp_path, progress=False, overrides=small, tensorboard_log=False
    )
    updates = DQN.load(first / "model.zip", device="cpu")._n_updates
    assert updates > 0
    kwargs = {"progress": False, "tensorboard_log": False, "trained_agent": first / "model.zip"}
    cont = train("dqn", S1, 100, 0, tmp_path, overrides=small, **kwargs)
    again = DQN.load(cont / "model.zip", device="cpu")
    assert again.num_timesteps == 500 and again._n_updates == updates  # still warming up
    longer = train("dqn", S1, 300, 0, tmp_path, overrides=small, **kwargs)
    assert DQN.load(longer / "model.zip", device="cpu")._n_updates > updates


@pytest.mark.parametrize(
    ("algo", "key", "value", "words"),
    [
        ("ppo", "n_steps", "-4", [">= 1"]),
        ("ppo", "n_steps", "0", [">= 1"]),
        ("ppo", "batch_size", "1", [">= 2", "normalize_advantage"]),
        ("ppo", "n_epochs", "0", [">= 1"]),
        ("ppo", "n_steps", "true", ["integer"]),
        ("maskable_ppo", "n_steps", "-4", [">= 1"]),
        ("maskable_ppo", "batch_size", "0", [">= 2"]),
        ("a2c", "n_steps", "0", [">= 1"]),
        ("recurrent_ppo", "n_epochs", "-1", [">= 1"]),
        ("dqn", "buffer_size", "0", [">= 1"]),
        ("dqn", "learning_starts", "-1", [">= 0"]),
        ("dqn", "batch_size", "0", [">= 1"]),
        ("dqn", "train_freq", "0", [">= 1"]),
        ("dqn", "train_freq", "[4, hour]", ["step", "episode"]),
        ("dqn", "train_freq", "[0, step]", [">= 1"]),
        ("dqn", "train_freq", "false", ["integer"]),
        ("dqn", "gradient_steps", "0", [">= 1", "-1"]),
        ("dqn", "target_update_interval", "0", [">= 1"]),
        ("dqn", "n_steps", "0", [">= 1"]),
        ("dqn", "stats_window_size", "0", [">= 1"]),
    ],
)
def test_a_bad_integer_hyperparameter_is_one_line_before_any_env(
    tmp_path, capsys, no_env, algo, key, value, words
):
    """Issue 24: SB3's AssertionError (or a ValueError deep in training) before, one line now."""
    config = tmp_path / f"{algo}.yaml"
    config.write_text(f"{S1}: {{n_timesteps: 64, {key}: {value}}}\n")
    out = tmp_path / "runs"
    argv = ["train", "--algo", algo, "--env", S1, "--out", str(out), "--config", str(config)]
    assert main([*argv, "--no-progress", "--verbose", "0"]) == 2
    err = error_line(capsys)
    for w in [str(config), key, *words]:
        assert w in err, (w, err)
    assert not out.exists()


def test_ppo_batch_size_1_without_advantage_normalization_is_allowed():
    from agents.rl.hyperparameters import check_hyperparameters, split_run_settings

    params = {"batch_size": 1, "normalize_advantage": False, "n_steps": 2}
    settings, rest = split_run_settings("ppo", params)
    check_hyperparameters("ppo", settings, rest, "x.yaml")  # no error


def test_a_one_step_ppo_rollout_is_refused(tmp_path, capsys, no_env):
    """SB3 asserts ``n_steps * n_envs > 1`` when it normalizes advantages."""
    assert bot_train(tmp_path / "runs", "-n", "64", "--hyperparams", "n_steps:1", "--n-envs", "1")
    err = error_line(capsys)
    assert "--hyperparams: n_steps" in err and "n_envs" in err


SHIPPED = sorted(p.relative_to(config_dir()) for p in config_dir().glob("agents/**/*.yaml"))


def test_the_shipped_configs_are_all_checked():
    assert len(SHIPPED) == 8, SHIPPED


@pytest.mark.parametrize("name", SHIPPED, ids=str)
def test_every_shipped_config_passes_the_checks(name):
    from agents.rl.hyperparameters import check_hyperparameters, split_run_settings

    path = config_dir() / name
    algo = path.stem
    for env_id in yaml.safe_load(path.read_text()):
        if env_id == "bot_train":  # bot train's own options, not an entry
            continue
        entry = load_hyperparameters(algo, env_id if env_id != "default" else S1, path)
        settings, params = split_run_settings(algo, entry)
        check_hyperparameters(algo, settings, params, path)


def test_out_under_a_file_is_one_line_before_any_env(tmp_path, capsys, no_env):
    """Issue 24: NotADirectoryError in new_run_dir before."""
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    assert bot_train(a_file / "runs", "-n", "64") == 2
    err = error_line(capsys)
    assert "out" in err and str(a_file) in err and "not a folder" in err


def test_out_is_checked_with_the_checker_of_bot_eval(tmp_path, capsys, no_env, monkeypatch):
    """The same check as bot eval's (a folder it refuses is refused, whoever runs the tests)."""
    from bot_env.validation import ConfigError

    seen = []

    def refuse(path, field="out"):
        seen.append((Path(path), field))
        raise ConfigError(f"{field}: got {str(path)!r}; allowed: a test's refusal")

    monkeypatch.setattr("agents.experiments.outputs.check_out_dir", refuse)
    assert bot_train(tmp_path / "runs", "-n", "64") == 2
    assert seen == [(tmp_path / "runs", "out")]
    assert "a test's refusal" in error_line(capsys)


def test_out_that_cannot_be_written_is_one_line_whoever_runs_the_tests(
    tmp_path, capsys, no_env, monkeypatch
):
    """A read-only --out parent, whoever runs the tests (root ignores mode bits): the
    checker's probe folder cannot be made. (A chmod-ed twin skipped under root was dropped.)"""

    def read_only(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr("agents.experiments.outputs.tempfile.mkdtemp", read_only)
    assert bot_train(tmp_path / "runs", "-n", "64") == 2
    err = error_line(capsys)
    assert "out" in err and str(tmp_path) in err and "not writable" in err
    assert not (tmp_path / "runs").exists()


def test_continuing_a_run_reads_what_it_was_trained_with(runs):
    """From its config.yaml: the entry and the bot_train section (issue 25)."""
    from agents.rl.continuation import continued_entry

    first = runs["first"]
    config = yaml.safe_load((first / "config.yaml").read_text())
    assert config["bot_train"][S1] == {"eval_freq": 384, "eval_episodes": 2, "vec": "dummy"}
    entry, source, line = continued_entry(first / "model.zip", "ppo", S1, None)
    assert source == str(first / "config.yaml") and str(first / "config.yaml") in line
    assert (entry["n_envs"], entry["n_steps"], entry["eval_freq"]) == (2, 128, 384)
