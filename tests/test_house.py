"""The house rules of ``bot_env`` and ``agents``, read from their source (docs/architecture.md).

No import cycle between modules or between the packages' parts, no import of another module's
private name, no use of another object's private attribute, no module over 600 lines. Each
rule is checked on the source text with ``ast``; a failure names the places.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

from helpers import ROOT

PACKAGES = ("bot_env", "agents")
MAX_MODULE_LINES = 600


def _modules() -> dict[str, Path]:
    out = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            out[name] = path
    return out


MODULES = _modules()
TREES = {name: ast.parse(path.read_text(), str(path)) for name, path in MODULES.items()}


def _resolve(module: str, node: ast.ImportFrom) -> str:
    """The absolute module of an ``ImportFrom`` (relative imports resolved)."""
    if not node.level:
        return node.module or ""
    base = module.split(".")
    if MODULES[module].name != "__init__.py":
        base = base[:-1]
    base = base[: len(base) - node.level + 1]
    return ".".join(base + ([node.module] if node.module else []))


def _imports(module: str) -> list[tuple[str, str | None, int]]:
    """(imported module, imported name or None, line) of every import, lazy ones included."""
    out = []
    for node in ast.walk(TREES[module]):
        if isinstance(node, ast.Import):
            out += [(alias.name, None, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(module, node)
            for alias in node.names:
                full = f"{target}.{alias.name}"
                if full in MODULES:  # "from package import module"
                    out.append((full, None, node.lineno))
                else:
                    out.append((target, alias.name, node.lineno))
    return [(m, n, line) for m, n, line in out if m.split(".")[0] in PACKAGES]


def _own_module(name: str) -> str:
    """The module of ours an imported dotted name lives in (its longest known prefix)."""
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        candidate = ".".join(parts[:k])
        if candidate in MODULES:
            return candidate
    return name


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one node (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def _module_edges() -> dict[str, set[str]]:
    edges: dict[str, set[str]] = defaultdict(set)
    for module in MODULES:
        for target, _, _ in _imports(module):
            own = _own_module(target)
            if own != module and own in MODULES and not module.startswith(own + "."):
                edges[module].add(own)
    return edges


def _part(module: str) -> str:
    """A package's part: ``bot_env.acoustics`` for ``bot_env.acoustics.field``."""
    return ".".join(module.split(".")[:2])


def test_no_import_cycle_between_modules():
    assert _cycles(_module_edges()) == []


def test_no_import_cycle_between_the_packages_parts():
    parts: dict[str, set[str]] = defaultdict(set)
    for module, targets in _module_edges().items():
        for target in targets:
            if _part(module) != _part(target):
                parts[_part(module)].add(_part(target))
    assert _cycles(parts) == []


def test_no_import_of_another_modules_private_name():
    bad = [
        f"{MODULES[m].relative_to(ROOT)}:{line} imports {target}.{name}"
        for m in MODULES
        for target, name, line in _imports(m)
        if name is not None and name.startswith("_") and not name.startswith("__")
    ]
    assert bad == []


def test_no_use_of_another_objects_private_attributes():
    """``obj._x`` only where ``obj`` is ``self`` or ``cls`` (or ``super()``)."""
    bad = []
    for m, tree in TREES.items():
        for node in ast.walk(tree):
            if not isinstance(node, ast.Attribute):
                continue
            attr = node.attr
            if not attr.startswith("_") or attr.startswith("__"):
                continue
            value = node.value
            if isinstance(value, ast.Name) and value.id in ("self", "cls"):
                continue
            if isinstance(value, ast.Call) and getattr(value.func, "id", None) == "super":
                continue
            bad.append(f"{MODULES[m].relative_to(ROOT)}:{node.lineno} {ast.unparse(node)}")
    assert bad == []


def test_no_module_over_600_lines():
    sizes = {m: MODULES[m].read_text().count("\n") for m in MODULES}
    assert {m: n for m, n in sizes.items() if n > MAX_MODULE_LINES} == {}


def test_every_package_and_config_folder_ships_in_a_wheel():
    """pyproject.toml lists its packages by hand: a new folder must be listed, or a wheel
    leaves it out (as it once left out ``bot_env.acoustics.reference``)."""
    import tomllib

    listed = set(
        tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    )
    found = {m for m, path in MODULES.items() if path.name == "__init__.py"}
    configs = {
        "bot_env._configs" + "".join(f".{p}" for p in d.relative_to(ROOT / "configs").parts)
        for d in [ROOT / "configs", *(ROOT / "configs").rglob("*")]
        if d.is_dir() and any(d.glob("*.yaml"))
    }
    assert (found | configs) - listed == set()
