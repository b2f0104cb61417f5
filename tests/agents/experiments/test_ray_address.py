"""A Ray address nothing answers at: one line, exit 2, at once, and nothing left behind (issue 25).

The address is probed with a TCP connection first (:func:`agents.experiments.parallel.
probe_ray_address`): Ray's own client would retry for about 35 s before giving up. ``ray.init``
is replaced by a spy, so a test that reached it would fail rather than wait.
"""

from __future__ import annotations

import importlib.util
import socket
import sys

import pytest
from helpers import ROOT

from agents.cli import main
from agents.experiments.parallel import probe_ray_address, ray_session
from bot_env.validation import ConfigError

ray = pytest.importorskip("ray")


def _closed_port() -> int:
    """A local TCP port nothing listens at (bound, then released)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
def no_ray_init(monkeypatch) -> list:
    """``ray.init`` calls, recorded; each fails as Ray fails with no cluster there."""
    calls: list = []

    def spy(*args, **kwargs):
        calls.append(kwargs.get("address"))
        raise ConnectionError("ray client connection timeout")  # after about 35 s, in Ray

    monkeypatch.setattr(ray, "init", spy)
    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    return calls


def _experiment(tmp_path) -> str:
    path = tmp_path / "exp.yaml"
    path.write_text(
        "envs: [bot_env/Scenario1-v0]\nagents: [greedy, oracle]\nreference: greedy\n"
        "seed: 5000\nepisodes: 1\nmedia: {agent: greedy, animations: false}\n"
    )
    return str(path)


@pytest.mark.parametrize("kind", ["no such host", "nothing listening"])
def test_bot_compare_with_an_unreachable_ray_address(
    kind, tmp_path, capsys, monkeypatch, no_ray_init
):
    address = "ray://nohost:1" if kind == "no such host" else f"127.0.0.1:{_closed_port()}"
    # the agents are fine (checked elsewhere); skip building their env, here only Ray matters
    monkeypatch.setattr("agents.experiments.compare.check_agents", lambda *args: None)
    out = tmp_path / "c"
    argv = ["compare", "--config", _experiment(tmp_path), "--backend", "ray"]
    argv += ["--ray-address", address, "--workers", "1", "--out", str(out), "--no-progress"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    assert err.startswith(f"bot compare: error: ray-address: got {address!r}"), err
    assert "ray start --head" in err
    assert ("nohost" in err) if kind == "no such host" else ("refused" in err.lower()), err
    assert no_ray_init == []  # refused before Ray was asked (and made to wait)
    assert not out.exists()  # no run folder left behind


def test_ray_session_probes_host_port_addresses_only(no_ray_init):
    with pytest.raises(ConfigError, match=r"^ray-address: got 'ray://nohost:1'; .*nohost"):
        with ray_session(1, "ray://nohost:1"):
            pass
    assert no_ray_init == []
    # 'auto' and other forms are left to ray.init (here the spy: Ray's own one-line error)
    for address in ("auto", "local"):
        probe_ray_address(address)
        with pytest.raises(ConfigError, match=r"ray-address: got .*ray start --head"):
            with ray_session(1, address):
                pass
    assert no_ray_init == ["auto", "local"]


def test_a_listening_address_passes_the_probe():
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen(1)
        port = server.getsockname()[1]
        probe_ray_address(f"127.0.0.1:{port}")
        probe_ray_address(f"ray://127.0.0.1:{port}")


def _script(name: str):
    """The module ``scripts/<name>.py``."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_tune_rl_with_an_unreachable_ray_address(tmp_path, capsys, no_ray_init):
    out = tmp_path / "tuning"
    argv = [
        "--algo",
        "ppo",
        "--env",
        "bot_env/Scenario1-v0",
        "--trials",
        "2",
        "--timesteps",
        "2048",
    ]
    argv += ["--out", str(out), "--backend", "ray"]
    argv += ["--ray-address", "ray://nohost:1", "--storage", f"sqlite:///{tmp_path / 's.db'}"]
    assert _script("tune_rl").main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "ray-address: got 'ray://nohost:1'" in err, err
    assert no_ray_init == [] and not out.exists() and not (tmp_path / "s.db").exists()


def test_train_baselines_with_an_unreachable_ray_address(tmp_path, capsys, monkeypatch):
    argv = ["train_baselines.py", "--backend", "ray", "--ray-address", "ray://nohost:1"]
    argv += ["--runs", str(tmp_path / "runs"), "--models", str(tmp_path / "models")]
    monkeypatch.setattr(sys, "argv", argv)
    with pytest.raises(SystemExit) as done:
        _script("train_baselines").main()
    assert done.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "ray-address: got 'ray://nohost:1'" in err, err
    assert not any(tmp_path.iterdir())
