"""mutmut's mutants of what mutmut 3 leaves alone: the numba kernels and the module constants.

mutmut 3 never mutates a decorated function (every ``@njit`` kernel) and drops its mutants of
module-level code (the constants). This driver makes those mutants with mutmut's own generator
(``mutmut.mutation.file_mutation.create_mutations``: the same operators, the same numbering
per function) on each module of ``MODULES`` with its ``@njit`` decorators removed, and keeps
the mutants inside the kernels (named as mutmut would, ``<module>.x_<kernel>__mutmut_<i>``)
and inside the upper-case module constants (``<module>.<NAME>__mutmut_<i>``).

Numba's JIT is off for the project (``numba.config.DISABLE_JIT``, set before ``bot_env`` is
imported; PyRAM, imported first, stays compiled so that the tests' TL fields are computed at
full speed), so every kernel is its Python function. The parent imports the package and runs
the modules' tests once (they must pass); each mutant then runs in a child forked from it: the
mutated function or constant replaces the original in its module and wherever a module
imported it by name (and in the module's default arguments), and pytest runs the module's
tests (``-x``). Exit codes as
mutmut's: 0 survived, 1 killed (a test failed or the mutant cannot even be defined), 36
timeout. The results go to ``mutants/njit/<path>.meta`` in mutmut's format
(``exit_code_by_key``), which ``scripts/mutation_score.py`` counts with mutmut's.

Usage, from the project's root: ``python scripts/mutate_kernels.py [--max-children 2]
[--mutants mutants] [--show NAME] [GLOB ...]`` (globs over the mutant names: only those run).
"""

from __future__ import annotations

import argparse
import difflib
import fnmatch
import importlib
import json
import os
import re
import shutil
import signal
import sys
import tempfile
import time
import types
from dataclasses import dataclass
from pathlib import Path
from typing import cast

ROOT = Path(__file__).resolve().parents[1]

#: the mutated modules and the tests that pin their kernels and constants (fast in Python)
MODULES: dict[str, list[str]] = {
    "bot_env/sim/kernels.py": ["tests/bot_env/sim/test_kernels.py"],
    "bot_env/sim/state.py": ["tests/bot_env/sim/test_state.py"],
    "bot_env/sim/features.py": ["tests/bot_env/sim/test_planner_features.py"],
    "bot_env/sim/observation.py": ["tests/bot_env/sim/test_observation.py"],
}
PYTEST_ARGS = ["-x", "-q", "-p", "no:cacheprovider"]
KILLED, SURVIVED, TIMEOUT = 1, 0, 36
CONSTANT = re.compile(r"^[A-Z][A-Z0-9_]*$")


@dataclass(frozen=True)
class Mutant:
    """One mutant: its name, module, the names it redefines and their old and new code."""

    name: str
    path: str
    module: str
    names: tuple[str, ...]
    original: str
    mutated: str


def disable_jit() -> None:
    """Numba's JIT off for every module imported from now on; PyRAM's kernels compiled first."""
    import pyram.PyRAM  # noqa: F401  (its numba functions compile now, with the JIT on)
    from numba.core import config as numba_config

    if any(name == "bot_env" or name.startswith("bot_env.") for name in sys.modules):
        raise RuntimeError("disable_jit: bot_env was imported with the JIT on")
    numba_config.DISABLE_JIT = True  # type: ignore[attr-defined]


def _is_njit(decorator) -> bool:
    import libcst as cst

    d = decorator.decorator
    func = d.func if isinstance(d, cst.Call) else d
    return isinstance(func, cst.Name) and func.value == "njit"


def _constant_names(stmt) -> tuple[str, ...]:
    """The upper-case names a top-level ``NAME = ...`` / ``A, B = ...`` statement binds."""
    import libcst as cst

    if not isinstance(stmt, cst.SimpleStatementLine) or len(stmt.body) != 1:
        return ()
    node = stmt.body[0]
    if isinstance(node, cst.Assign) and len(node.targets) == 1:
        target = node.targets[0].target
    elif isinstance(node, cst.AnnAssign) and node.value is not None:
        target = node.target
    else:
        return ()
    items = [e.value for e in target.elements] if isinstance(target, cst.Tuple) else [target]
    names = tuple(i.value for i in items if isinstance(i, cst.Name))
    ok = len(names) == len(items) and all(CONSTANT.match(n) for n in names)
    return names if ok and "__all__" not in names else ()


def _walk_ids(node) -> set[int]:
    out, stack = set(), [node]
    while stack:
        current = stack.pop()
        out.add(id(current))
        stack.extend(current.children)
    return out


def make_mutants(path: str) -> list[Mutant]:
    """The mutants (mutmut's) of the kernels and the constants of the module at ``path``."""
    import libcst as cst
    from mutmut.mutation.file_mutation import create_mutations, deep_replace

    source = (ROOT / path).read_text(encoding="utf-8")
    parsed = cst.parse_module(source)
    kernels = set()
    body = []
    for stmt in parsed.body:
        if isinstance(stmt, cst.FunctionDef) and any(_is_njit(d) for d in stmt.decorators):
            kernels.add(stmt.name.value)
            stmt = stmt.with_changes(decorators=[d for d in stmt.decorators if not _is_njit(d)])
        body.append(stmt)
    stripped = parsed.with_changes(body=body).code
    module, mutations, _, _ = create_mutations(path, stripped)
    modname = path[: -len(".py")].replace("/", ".")
    Statement = cst.SimpleStatementLine | cst.BaseCompoundStatement
    # top-level statement -> (mangled name, names it binds)
    owners: dict[cst.CSTNode, tuple[str, tuple[str, ...]]] = {}
    ids: dict[cst.CSTNode, set[int]] = {}
    for stmt in module.body:
        if isinstance(stmt, cst.FunctionDef) and stmt.name.value in kernels:
            owners[stmt] = (f"x_{stmt.name.value}", (stmt.name.value,))
        elif names := _constant_names(stmt):
            owners[stmt] = ("_".join(names), names)
            ids[stmt] = _walk_ids(stmt)
    counts: dict[cst.CSTNode, int] = {}
    out = []
    for m in mutations:
        owner: cst.CSTNode | None = m.contained_by_top_level_function
        if owner is None:  # module-level code: a constant's statement, if any
            owner = next((s for s, i in ids.items() if id(m.original_node) in i), None)
        if owner is None or owner not in owners:
            continue
        counts[owner] = counts.get(owner, 0) + 1
        mangled, names = owners[owner]
        mutated = cast(Statement, deep_replace(owner, m.original_node, m.mutated_node))
        out.append(
            Mutant(
                name=f"{modname}.{mangled}__mutmut_{counts[owner]}",
                path=path,
                module=modname,
                names=names,
                original=cst.Module(body=[cast(Statement, owner)]).code,
                mutated=cst.Module(body=[mutated]).code,
            )
        )
    return out


def _functions_of(module: types.ModuleType) -> list[types.FunctionType]:
    out = []
    for obj in vars(module).values():
        if isinstance(obj, types.FunctionType):
            out.append(obj)
        elif isinstance(obj, type) and obj.__module__ == module.__name__:
            for v in vars(obj).values():
                f = getattr(v, "__func__", v)
                if isinstance(f, types.FunctionType):
                    out.append(f)
    return out


def apply(mutant: Mutant) -> None:
    """Put ``mutant`` in place: in its module, where others imported it, in default arguments."""
    module = importlib.import_module(mutant.module)
    space = vars(module)
    old = {n: space[n] for n in mutant.names}
    code = "from __future__ import annotations\n" + mutant.mutated
    exec(compile(code, f"<{mutant.name}>", "exec"), space)
    for n in mutant.names:
        new = space[n]
        for other in list(sys.modules.values()):
            d = getattr(other, "__dict__", None)
            if isinstance(d, dict) and d is not space and d.get(n) is old[n]:
                d[n] = new
        for f in _functions_of(module):
            if f.__defaults__ and any(x is old[n] for x in f.__defaults__):
                f.__defaults__ = tuple(new if x is old[n] else x for x in f.__defaults__)


def _child(mutant: Mutant, tests: list[str], limit_s: int, basetemp: str) -> None:
    """In the forked child: apply the mutant, run the tests quietly, exit with the verdict."""
    code = KILLED
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        signal.signal(signal.SIGALRM, signal.SIG_DFL)
        signal.alarm(limit_s)
        import pytest

        try:
            apply(mutant)
        except Exception:  # the mutant cannot even be defined: every import fails
            os._exit(KILLED)
        rc = pytest.main([*tests, *PYTEST_ARGS, f"--basetemp={basetemp}"])
        code = SURVIVED if rc == 0 else KILLED
    finally:
        os._exit(code)


def run(mutants: list[Mutant], max_children: int, limits: dict[str, int]) -> dict[str, int]:
    """Each mutant in a forked child, ``max_children`` at a time; exit code by name."""
    results: dict[str, int] = {}
    running: dict[int, str] = {}
    scratch = tempfile.mkdtemp(prefix="njit-mutants-")
    todo = list(mutants)
    try:
        while todo or running:
            while todo and len(running) < max_children:
                m = todo.pop(0)
                basetemp = os.path.join(scratch, m.name)
                pid = os.fork()
                if pid == 0:
                    _child(m, MODULES[m.path], limits[m.path], basetemp)
                running[pid] = m.name
            pid, status = os.wait()
            name = running.pop(pid)
            if os.WIFSIGNALED(status):
                results[name] = TIMEOUT if os.WTERMSIG(status) == signal.SIGALRM else KILLED
            else:
                results[name] = os.WEXITSTATUS(status)
            mark = {KILLED: "killed", SURVIVED: "SURVIVED", TIMEOUT: "timeout"}
            print(f"{mark.get(results[name], results[name])}: {name}", flush=True)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return results


def save(results: dict[str, int], mutants: list[Mutant], folder: Path) -> None:
    """Merge ``results`` into ``folder/njit/<path>.meta`` (mutmut's format), per module."""
    for path in MODULES:
        names = [m.name for m in mutants if m.path == path]
        meta = folder / "njit" / f"{path}.meta"
        codes = {}
        if meta.exists():
            codes = json.loads(meta.read_text(encoding="utf-8"))["exit_code_by_key"]
        # the mutants generated now; a result not run this time stays from an earlier run
        codes = {n: results.get(n, codes.get(n)) for n in names}
        meta.parent.mkdir(parents=True, exist_ok=True)
        meta.write_text(json.dumps({"exit_code_by_key": codes}, indent=1), encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("globs", nargs="*", help="run only the mutants matching one of these")
    parser.add_argument("--max-children", type=int, default=2)
    parser.add_argument("--mutants", type=Path, default=Path("mutants"))
    parser.add_argument("--show", metavar="NAME", help="print one mutant's diff and stop")
    args = parser.parse_args(argv)
    if args.max_children < 1:
        parser.error(f"--max-children: {args.max_children}; allowed: >= 1")
    os.chdir(ROOT)
    sys.path[:0] = [str(ROOT), str(ROOT / "tests")]
    mutants = [m for path in MODULES for m in make_mutants(path)]
    if args.show:
        found = [m for m in mutants if m.name == args.show]
        if not found:
            print(f"--show: no mutant {args.show!r}", file=sys.stderr)
            return 1
        m = found[0]
        diff = difflib.unified_diff(
            m.original.splitlines(), m.mutated.splitlines(), m.path, m.name, lineterm=""
        )
        print("\n".join(diff))
        return 0
    chosen = [
        m for m in mutants if not args.globs or any(fnmatch.fnmatch(m.name, g) for g in args.globs)
    ]
    paths = sorted({m.path for m in chosen})
    disable_jit()
    import pytest

    limits = {}
    for path in paths:  # the clean run: warms the parent the children fork from
        start = time.monotonic()
        rc = pytest.main([*MODULES[path], "-q", "-p", "no:cacheprovider"])
        if rc != 0:
            print(f"the tests of {path} fail without a mutant (exit {rc})", file=sys.stderr)
            return 1
        limits[path] = int(max(30.0, 10 * (time.monotonic() - start)))
    print(f"{len(chosen)} mutants of {len(mutants)} (njit kernels and module constants)")
    results = run(chosen, args.max_children, limits)
    save(results, mutants, args.mutants)
    survived = sorted(n for n, c in results.items() if c != KILLED)
    for name in survived:
        print(f"not killed ({results[name]}): {name}")
    print(f"{len(results) - len(survived)} killed, {len(survived)} not killed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
