"""scripts/mutate_kernels.py: mutmut's mutants of the njit kernels and constants, put in place."""

from __future__ import annotations

import ast
import importlib.util
import re
import sys
import types
from pathlib import Path

import pytest

pytest.importorskip("mutmut")

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "mutate_kernels.py"
KERNELS = {
    "advance_rows",
    "mask_rows",
    "velocity_rows",
    "losses_rows",
    "clip_rows",
    "estimates_rows",
}


@pytest.fixture(scope="module")
def driver():
    spec = importlib.util.spec_from_file_location("mutate_kernels", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules["mutate_kernels"] = module  # its dataclass looks its module up
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        del sys.modules["mutate_kernels"]


def _numbers(names, prefix):
    return sorted(int(n.rsplit("_", 1)[1]) for n in names if n.startswith(prefix + "__mutmut_"))


def test_every_kernel_is_mutated_and_named_as_mutmut_would(driver):
    mutants = driver.make_mutants("bot_env/sim/kernels.py")
    names = [m.name for m in mutants]
    assert len(names) == len(set(names)) > 100
    seen = set()
    for m in mutants:
        match = re.fullmatch(r"bot_env\.sim\.kernels\.x_(\w+)__mutmut_(\d+)", m.name)
        assert match, m.name
        seen.add(match[1])
        assert m.names == (match[1],) and m.module == "bot_env.sim.kernels"
        assert m.mutated != m.original
        tree = ast.parse(m.mutated)  # one function, the kernel, its decorator removed
        (func,) = tree.body
        assert isinstance(func, ast.FunctionDef) and func.name == match[1]
        assert not func.decorator_list
    assert seen == KERNELS
    for kernel in KERNELS:  # numbered 1..n per function, as mutmut's
        found = _numbers(names, f"bot_env.sim.kernels.x_{kernel}")
        assert found == list(range(1, len(found) + 1))


def test_module_constants_are_mutated_and_plain_functions_left_to_mutmut(driver):
    mutants = driver.make_mutants("bot_env/sim/observation.py")
    owners = {m.name.rsplit(".", 1)[1].split("__mutmut_")[0] for m in mutants}
    assert owners == {
        "CARRIER_LOW",
        "CARRIER_HIGH",
        "TARGET_LOW",
        "TARGET_HIGH",
        "TARGET_ENTRIES",
        "x_observation_rows",
    }  # observation_space is mutmut's; __all__ is no behaviour
    features = driver.make_mutants("bot_env/sim/features.py")
    pair = [m for m in features if m.names == ("PLANNER_LOW", "PLANNER_HIGH")]
    assert pair and pair[0].name == "bot_env.sim.features.PLANNER_LOW_PLANNER_HIGH__mutmut_1"
    assert not any("PlannerFeatures" in m.name or "check_obs" in m.name for m in features)


def test_apply_puts_the_mutant_wherever_the_original_was(driver, monkeypatch):
    home = types.ModuleType("fake_home")
    exec(
        "LIMIT = 3.0\ndef f(x):\n    return x + LIMIT\ndef g(y=LIMIT):\n    return y\n", vars(home)
    )
    user = types.ModuleType("fake_user")
    user.f, user.LIMIT, user.other = home.f, home.LIMIT, home.f
    monkeypatch.setitem(sys.modules, "fake_home", home)
    monkeypatch.setitem(sys.modules, "fake_user", user)
    mutant = driver.Mutant(
        "fake_home.x_f__mutmut_1",
        "fake_home.py",
        "fake_home",
        ("f",),
        "",
        "def f(x):\n    return x - LIMIT\n",
    )
    driver.apply(mutant)
    assert home.f(1.0) == -2.0 and user.f is home.f
    assert user.other(1.0) == 4.0  # another name: left alone
    const = driver.Mutant(
        "fake_home.LIMIT__mutmut_1", "fake_home.py", "fake_home", ("LIMIT",), "", "LIMIT = 4.0\n"
    )
    driver.apply(const)
    assert home.f(1.0) == -3.0 and user.LIMIT == 4.0
    assert home.g() == 4.0  # a default argument taken from the constant follows it
