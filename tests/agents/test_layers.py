"""The import rule of the layers, checked over every module's imports (lazy ones included).

* ``bot_env`` never imports ``agents``;
* the policies (``agents.base``, ``agents.baselines``, ``agents.registry``,
  ``agents.planning``, ``agents.rl``) never import the experiments layer or the CLI;
* the experiments layer never imports the CLI;
* within the policies, ``agents.baselines`` imports ``agents.planning``, never the reverse.
"""

from __future__ import annotations

import ast

from helpers import ROOT

POLICY_MODULES = (
    "agents.base",
    "agents.baselines",
    "agents.registry",
    "agents.planning",
    "agents.rl",
)


def modules(package: str) -> dict[str, set[str]]:
    """Every module of ``package`` and the modules it imports (absolute names)."""
    out = {}
    for path in sorted((ROOT / package.replace(".", "/")).rglob("*.py")):
        rel = path.relative_to(ROOT).with_suffix("")
        name = ".".join(p for p in rel.parts if p != "__init__")
        imported = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                imported |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                imported.add(node.module)
                imported |= {f"{node.module}.{a.name}" for a in node.names}
        out[name] = imported
    return out


def _under(name: str, prefix: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


def violations(package: str, is_source, forbidden: tuple[str, ...]) -> list[str]:
    return [
        f"{mod} imports {imp}"
        for mod, imports in modules(package).items()
        if is_source(mod)
        for imp in sorted(imports)
        if any(_under(imp, f) for f in forbidden)
    ]


def test_bot_env_never_imports_agents():
    assert violations("bot_env", lambda m: True, ("agents",)) == []


def test_policies_never_import_experiments_or_cli():
    def is_policy(m):
        return any(_under(m, p) for p in POLICY_MODULES)

    assert violations("agents", is_policy, ("agents.experiments", "agents.cli")) == []


def test_experiments_never_import_the_cli():
    found = violations("agents", lambda m: _under(m, "agents.experiments"), ("agents.cli",))
    assert found == []


def test_planning_never_imports_the_baselines():
    # the baselines build on the planning helpers (agents.planning.belief_paths), not the reverse
    found = violations("agents", lambda m: _under(m, "agents.planning"), ("agents.baselines",))
    assert found == []


def test_the_rule_checker_sees_lazy_imports():
    # the env imports its renderer inside render(): a function-level import is found like a
    # top-level one, so a lazy import across layers cannot hide from the tests above
    assert "bot_env.render.episode" in modules("bot_env")["bot_env.envs.bot_env"]
