"""Every shipped hyperparameter file trains in rl-zoo3 itself (issue 25).

``python -m rl_zoo3.train --algo ALGO --env bot_env/Scenario1-v0 --gym-packages bot_env -conf
FILE`` for each of ``configs/agents/*.yaml`` and ``configs/agents/converged/*.yaml``, run in
this process through rl-zoo3's own ``train()`` (its argument parser, ``ExperimentManager``,
model constructor and saving), for a few hundred steps: 2 envs and short rollouts
(``-params``), cheap acoustics (``--env-kwargs``), no evaluation. Every other key of the file's
entry reaches the algorithm's constructor as the file gives it: a key rl-zoo3 does not know
(``vec`` did, in the converged files) would end in a ``TypeError``. The saved model must
carry the file's values, and load here with its rl-zoo3 run record.
"""

from __future__ import annotations

import json
import sys
import zipfile
from pathlib import Path

import pytest
from helpers import ROOT

import bot_env  # noqa: F401
from agents.rl.continuation import saved_value
from agents.rl.hyperparameters import load_hyperparameters
from agents.rl.model_loading import check_model

rl_zoo3_utils = pytest.importorskip("rl_zoo3.utils")  # the dev extra installs rl-zoo3

S1 = "bot_env/Scenario1-v0"
ZOO_NAME = S1.replace("/", "-")
FILES = sorted(
    [*(ROOT / "configs/agents").glob("*.yaml"), *(ROOT / "configs/agents/converged").glob("*.yaml")]
)
#: each file's algorithm by rl-zoo3's name (MaskablePPO: ppo_mask if rl-zoo3 has it)
ZOO_NAMES = {
    "ppo": "ppo",
    "a2c": "a2c",
    "dqn": "dqn",
    "recurrent_ppo": "ppo_lstm",
    "maskable_ppo": "ppo_mask" if "ppo_mask" in rl_zoo3_utils.ALGOS else "ppo",
}
#: a few hundred steps: 2 envs, short rollouts (A2C's are short already), DQN learning early
TINY = {
    "ppo": ["n_envs:2", "n_steps:64", "batch_size:64", "n_epochs:1"],
    "maskable_ppo": ["n_envs:2", "n_steps:64", "batch_size:64", "n_epochs:1"],
    "recurrent_ppo": ["n_envs:2", "n_steps:64", "batch_size:64", "n_epochs:1"],
    "a2c": ["n_envs:2"],
    "dqn": ["n_envs:2", "learning_starts:64"],
}
#: cheap acoustics: the same spaces and scenario name (as test_rl_loading.py), as rl-zoo3 takes it
COARSE = (
    "fields:dict(grid=dict(range_step=1000.0, depth_step=50.0), "
    "solver=dict(dr_wavelengths=30.0, dz_wavelengths=0.25))"
)
#: the entry values the saved model must carry (where the entry sets them)
CARRIED = ("gamma", "learning_rate", "gae_lambda", "ent_coef", "max_grad_norm", "buffer_size")


def test_every_shipped_file_is_trained_here():
    names = {p.relative_to(ROOT / "configs/agents").as_posix() for p in FILES}
    assert {"ppo.yaml", "converged/ppo.yaml", "converged/maskable_ppo.yaml"} <= names
    assert {p.stem for p in FILES} <= set(ZOO_NAMES)


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.relative_to(ROOT / "configs").as_posix())
def test_a_shipped_file_trains_in_rl_zoo3(path: Path, tmp_path, monkeypatch):
    from rl_zoo3.train import train as zoo_train

    algo = path.stem
    zoo = ZOO_NAMES[algo]
    argv = ["--algo", zoo, "--env", S1, "--gym-packages", "bot_env", "-conf", str(path)]
    argv += ["-n", "256", "-f", str(tmp_path), "--eval-freq", "-1", "--num-threads", "1"]
    argv += ["--seed", "0", "--verbose", "0", "--env-kwargs", COARSE, "-params", *TINY[algo]]
    monkeypatch.setattr(sys, "argv", ["rl_zoo3.train", *argv])
    zoo_train()
    run = tmp_path / zoo / f"{ZOO_NAME}_1"
    model = run / f"{ZOO_NAME}.zip"
    assert model.is_file(), sorted(p.name for p in tmp_path.rglob("*"))
    with zipfile.ZipFile(model) as archive:
        data = json.loads(archive.read("data"))
    entry = load_hyperparameters(algo, S1, path)
    for key in CARRIED:
        if isinstance(entry.get(key), (int, float)):
            assert saved_value(data[key]) == pytest.approx(entry[key], rel=1e-12), key
    assert data["n_envs"] == 2 and data["num_timesteps"] >= 256
    if zoo != "ppo" or algo == "ppo":  # MaskablePPO trained as PPO loads as PPO only
        record = check_model(algo, model, S1)  # bot eval's loading: its run record read
        assert record is not None and record.algo == algo and record.seed == 0
