"""Loading a trained model: it must fit the env, carry its statistics and its run record.

Every case uses the committed models of ``models/`` (or copies of them) and envs with coarse
TL fields (the spaces and the scenario are those of the shipped scenarios; only the acoustics
are cheap), so nothing here trains or computes a full-size field.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import gymnasium as gym
import pytest
import yaml
from helpers import ROOT

import bot_env  # noqa: F401
from agents.registry import make_agent, parse_agent_spec
from agents.rl.model_loading import UncheckedModelWarning, check_model, scenario_spaces
from bot_env.validation import ConfigError

#: cheap acoustics for the shipped scenarios (coarse grid and solver): same spaces, same name
COARSE = {
    "fields": {
        "grid": {"range_step": 1000.0, "depth_step": 50.0},
        "solver": {"dr_wavelengths": 30.0, "dz_wavelengths": 0.25},
    }
}
S1, S2, S3 = (f"bot_env/Scenario{i}-v0" for i in (1, 2, 3))


@pytest.fixture(scope="module")
def envs() -> dict[str, gym.Env]:
    return {env_id: gym.make(env_id, **COARSE) for env_id in (S1, S2, S3)}


def committed(algo: str, env_id: str, seed: int = 0) -> Path:
    return ROOT / "models" / algo / env_id.replace("/", "_") / f"{seed}.zip"


def copy_model(
    root: Path,
    algo: str = "ppo",
    env_id: str = S1,
    seed: int = 0,
    *,
    stats: bool = True,
    record: dict | None = None,
    manifest: bool = True,
    hashes: bool = True,
) -> Path:
    """A committed model copied into ``root/<algo>/<env>/<seed>.zip`` (a models folder).

    With its statistics if ``stats``, and a ``manifest.json`` holding its committed record
    (updated by ``record``; without its SHA-256 fields unless ``hashes``, so that files
    changed on purpose reach the loader's own checks) if ``manifest``.
    """
    src = committed(algo, env_id, seed)
    dest = root / algo / env_id.replace("/", "_") / f"{seed}.zip"
    dest.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(src, dest)
    if stats:
        shutil.copy(
            src.with_name(f"{seed}.vecnormalize.pkl"), dest.with_name(f"{seed}.vecnormalize.pkl")
        )
    if manifest:
        records = json.loads((ROOT / "models" / "manifest.json").read_text())
        rec = next(r for r in records if (r["algo"], r["env"], r["seed"]) == (algo, env_id, seed))
        rec = {k: v for k, v in rec.items() if hashes or not k.endswith("_sha256")}
        (root / "manifest.json").write_text(json.dumps([{**rec, **(record or {})}]))
    return dest


def one_line(err: pytest.ExceptionInfo) -> str:
    text = str(err.value)
    assert "\n" not in text, text
    return text


def test_committed_models_load_on_their_scenario(envs):
    for algo in ("ppo", "dqn", "maskable_ppo"):
        agent = make_agent(f"{algo}:{committed(algo, S1)}", envs[S1])
        assert agent.normalizer is not None
        assert agent.run_record is not None
        assert (agent.run_record.env, agent.run_record.seed, agent.run_record.n_envs) == (S1, 0, 64)


def test_a_model_of_another_scenario_is_refused_naming_both(envs):
    # the case: a 5-action Scenario1 model acting in the 45-action Scenario3
    with pytest.raises(ConfigError) as err:
        make_agent(f"ppo:{committed('ppo', S1)}", envs[S3])
    text = one_line(err)
    assert "bot_env/Scenario1-v0" in text and "bot_env/Scenario3-v0" in text


@pytest.mark.parametrize(
    ("env_id", "words"),
    [(S3, ["action space", "Discrete(5)", "Discrete(45)"]), (S2, ["observation", "13", "22"])],
)
def test_spaces_are_compared_even_without_a_run_record(envs, tmp_path, env_id, words):
    path = copy_model(tmp_path, manifest=False)
    with pytest.warns(UncheckedModelWarning, match="run record"), pytest.raises(ConfigError) as err:
        make_agent(f"ppo:{path}", envs[env_id])
    text = one_line(err)
    for w in words:
        assert w in text, (w, text)


def test_a_model_recorded_for_another_algorithm_is_refused(envs):
    with pytest.raises(ConfigError) as err:
        make_agent(f"ppo:{committed('dqn', S1)}", envs[S1])
    assert "dqn" in one_line(err) and "ppo" in str(err.value)


def test_missing_statistics_are_refused_unless_normalize_is_false(envs, tmp_path):
    path = copy_model(tmp_path, stats=False)
    with pytest.raises(ConfigError) as err:
        make_agent(f"ppo:{path}", envs[S1])
    text = one_line(err)
    assert "vecnormalize.pkl" in text and "--no-normalize" in text and "normalize" in text
    agent = make_agent({"name": "ppo", "path": str(path), "normalize": False}, envs[S1])
    assert agent.normalizer is None
    assert agent.name == f"ppo:{path}(normalize=False)"
    # the statistics exist, but the user asks for raw observations: no normalization
    raw = make_agent(
        {"name": "ppo", "path": str(committed("ppo", S1)), "normalize": False}, envs[S1]
    )
    assert raw.normalizer is None


def test_normalize_option_must_be_a_bool():
    with pytest.raises(ConfigError, match=r"agent\.ppo.*normalize"):
        parse_agent_spec({"name": "ppo", "path": "m.zip", "normalize": "no"})
    assert (
        parse_agent_spec({"name": "ppo", "path": "m.zip", "normalize": True}).label == "ppo:m.zip"
    )


@pytest.mark.filterwarnings("ignore::agents.rl.model_files.UnhashedModelWarning")
def test_corrupt_statistics_are_one_line_naming_the_file(envs, tmp_path):
    path = copy_model(tmp_path, hashes=False)
    stats = path.with_name("0.vecnormalize.pkl")
    stats.write_bytes(b"not a pickle at all")
    with pytest.raises(ConfigError) as err:
        make_agent(f"ppo:{path}", envs[S1])
    assert str(stats) in one_line(err) and "could not be loaded" in one_line(err)


@pytest.mark.filterwarnings("ignore::agents.rl.model_files.UnhashedModelWarning")
def test_statistics_of_another_shape_are_refused(envs, tmp_path):
    path = copy_model(tmp_path, hashes=False)
    other = committed("ppo", S2).with_name("0.vecnormalize.pkl")  # 22 observations, not 13
    shutil.copy(other, path.with_name("0.vecnormalize.pkl"))
    with pytest.raises(ConfigError) as err:
        make_agent(f"ppo:{path}", envs[S1])
    assert "0.vecnormalize.pkl" in one_line(err) and "sha256" not in one_line(err)


def _fake_run(tmp_path: Path, env_id: str = S1, normalize: bool = True, n_envs: int = 4) -> Path:
    """A ``bot train`` run folder made of a committed model (no training)."""
    run = tmp_path / "run"
    run.mkdir()
    src = committed("ppo", S1)
    shutil.copy(src, run / "model.zip")
    if normalize:
        shutil.copy(src.with_name("0.vecnormalize.pkl"), run / "vecnormalize.pkl")
    (run / "run.json").write_text(json.dumps({"algo": "ppo", "env": env_id, "seed": 7}))
    (run / "config.yaml").write_text(yaml.safe_dump({"n_envs": n_envs, "normalize": normalize}))
    return run / "model.zip"


def test_the_run_record_of_a_bot_train_run(envs, tmp_path):
    agent = make_agent(f"ppo:{_fake_run(tmp_path)}", envs[S1])
    rec = agent.run_record
    assert (rec.algo, rec.env, rec.seed, rec.n_envs, rec.normalize) == ("ppo", S1, 7, 4, True)
    assert rec.source.name == "run.json"


def test_a_run_trained_unnormalized_needs_no_statistics(envs, tmp_path):
    agent = make_agent(f"ppo:{_fake_run(tmp_path, normalize=False)}", envs[S1])
    assert agent.normalizer is None


def test_a_run_recorded_for_another_scenario_is_refused(envs, tmp_path):
    with pytest.raises(ConfigError) as err:
        make_agent(f"ppo:{_fake_run(tmp_path, env_id=S2)}", envs[S1])
    text = one_line(err)
    assert "bot_env/Scenario2-v0" in text and "bot_env/Scenario1-v0" in text and "run.json" in text


def test_corrupt_run_record_is_one_line(envs, tmp_path):
    path = _fake_run(tmp_path)
    path.with_name("run.json").write_text("{not json")
    with pytest.raises(ConfigError) as err:
        make_agent(f"ppo:{path}", envs[S1])
    assert "run.json" in one_line(err)


def test_the_env_free_check_agrees_with_the_agent(envs):
    """``bot eval`` checks a model from the scenario file alone, before any field is built."""
    obs, act, name = scenario_spaces(S3)
    assert obs == envs[S3].observation_space and act == envs[S3].action_space
    assert name == "scenario3"
    with pytest.raises(ConfigError, match="Scenario3"):
        check_model("ppo", committed("ppo", S1), S3)
    assert check_model("ppo", committed("ppo", S1), S1).seed == 0
