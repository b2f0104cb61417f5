"""rl-zoo3's file formats, read without running code and written so that rl-zoo3 reads them.

rl-zoo3 ``eval``-s the Python expressions of its YAML and of its ``KEY:VALUE`` pairs. A
hyperparameter file should not be able to run code, so :func:`parse_expression` reads those
strings with :mod:`ast` and accepts only what such files hold (literals, lists, tuples,
mappings, and the classes ``nn.<Module>`` / ``th.optim.<Optimizer>``).

rl-zoo3 saves its runs as ``<log folder>/<algo>/<env name>_<k>/`` with ``<env name>.zip``,
``best_model.zip``, checkpoints and, in the sub-folder ``<env name>/``, ``vecnormalize.pkl``,
``config.yml`` and ``args.yml`` (dumped ``OrderedDict`` objects, read by
:func:`load_zoo_yaml`); ``<env name>`` is the env id with ``/`` replaced by ``-``.
"""

from __future__ import annotations

import ast
import inspect
from pathlib import Path
from typing import Any

import yaml

from bot_env.validation import ConfigError, fail

#: our algorithm names and rl-zoo3's (``rl_zoo3/utils.py`` ``ALGOS``); MaskablePPO is not in
#: rl-zoo3
ZOO_ALGOS = {"ppo": "ppo", "dqn": "dqn", "a2c": "a2c", "recurrent_ppo": "ppo_lstm"}
#: the modules a class in a zoo expression may come from, by the name rl-zoo3 has in scope
_MODULES = {
    "nn": "torch.nn",
    "th.nn": "torch.nn",
    "torch.nn": "torch.nn",
    "th.optim": "torch.optim",
    "torch.optim": "torch.optim",
}
#: how a class is written back, by its module
_PREFIXES = {"torch.nn": "nn", "torch.optim": "th.optim"}
_ALLOWED = (
    "a Python literal as rl-zoo3 writes it: numbers, strings, True/False/None, lists, "
    "dict(...) or {...}, and classes nn.<Module> or th.optim.<Optimizer> (parsed, never "
    "evaluated)"
)


def _dotted(node: ast.AST) -> str | None:
    """``a.b.c`` of a chain of attribute accesses on a name, else None."""
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        head = _dotted(node.value)
        return None if head is None else f"{head}.{node.attr}"
    return None


def _class(dotted: str, text: str, field: str) -> type:
    """The class ``nn.Tanh`` etc. names; a ConfigError for anything else."""
    import importlib

    import torch

    module_name, _, name = dotted.rpartition(".")
    if module_name not in _MODULES:
        raise fail(field, text, f"{_ALLOWED}; {dotted!r} is none of these")
    module = importlib.import_module(_MODULES[module_name])
    obj = getattr(module, name, None)
    base = torch.nn.Module if _MODULES[module_name] == "torch.nn" else torch.optim.Optimizer
    if not (inspect.isclass(obj) and issubclass(obj, base)):
        raise fail(field, text, f"{_ALLOWED}; {dotted!r} is not a class of {module.__name__}")
    return obj


def _value(node: ast.AST, text: str, field: str) -> Any:
    """The value of one node of a zoo expression (see the module docstring)."""
    if isinstance(node, ast.Constant) and isinstance(
        node.value, (bool, int, float, str, type(None))
    ):
        return node.value
    if (
        isinstance(node, ast.UnaryOp)
        and isinstance(node.op, (ast.USub, ast.UAdd))
        and isinstance(node.operand, ast.Constant)
        and isinstance(node.operand.value, (int, float))
        and not isinstance(node.operand.value, bool)
    ):
        return -node.operand.value if isinstance(node.op, ast.USub) else node.operand.value
    if isinstance(node, ast.List):
        return [_value(e, text, field) for e in node.elts]
    if isinstance(node, ast.Tuple):
        return tuple(_value(e, text, field) for e in node.elts)
    if isinstance(node, ast.Dict):
        if any(k is None for k in node.keys):
            raise fail(field, text, _ALLOWED)
        return {
            _value(k, text, field): _value(v, text, field)
            for k, v in zip(node.keys, node.values, strict=True)
            if k is not None
        }
    if isinstance(node, ast.Call) and _dotted(node.func) == "dict" and not node.args:
        if any(kw.arg is None for kw in node.keywords):
            raise fail(field, text, _ALLOWED)
        return {str(kw.arg): _value(kw.value, text, field) for kw in node.keywords}
    dotted = _dotted(node)
    if dotted is not None and "." in dotted:
        return _class(dotted, text, field)
    raise fail(field, text, _ALLOWED)


def parse_expression(text: str, field: str) -> Any:
    """The value of a zoo expression string (``"dict(net_arch=[64], activation_fn=nn.Tanh)"``).

    Raises
    ------
    ConfigError
        One line naming ``field`` for anything else (a call other than ``dict``, a name, an
        operator, a syntax error).
    """
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError:
        raise fail(field, text, _ALLOWED) from None
    return _value(tree.body, text, field)


def render_expression(value: Any, field: str = "value") -> str:
    """A value as a zoo expression string that rl-zoo3's ``eval`` turns back into it.

    Mappings with identifier keys as ``dict(k=v)``, classes of ``torch.nn`` as ``nn.Name`` and
    of ``torch.optim`` as ``th.optim.Name``; a ConfigError for anything else.
    """
    if isinstance(value, type):
        module = value.__module__
        prefix = next(
            (p for m, p in _PREFIXES.items() if module == m or module.startswith(m + ".")), None
        )
        if prefix is None or _class(f"{prefix}.{value.__name__}", repr(value), field) is not value:
            raise fail(field, value, "a class of torch.nn or torch.optim")
        return f"{prefix}.{value.__name__}"
    if isinstance(value, dict):
        items = [(k, render_expression(v, f"{field}.{k}")) for k, v in value.items()]
        if all(isinstance(k, str) and k.isidentifier() for k, _ in items):
            return "dict(" + ", ".join(f"{k}={v}" for k, v in items) + ")"
        return "{" + ", ".join(f"{render_expression(k, field)}: {v}" for k, v in items) + "}"
    if isinstance(value, list):
        return "[" + ", ".join(render_expression(v, field) for v in value) + "]"
    if isinstance(value, tuple):
        inner = ", ".join(render_expression(v, field) for v in value)
        return f"({inner},)" if len(value) == 1 else f"({inner})"
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):  # a numpy scalar
        value = value.item()
    if value is None or isinstance(value, (bool, int, float, str)):
        return repr(value)
    raise fail(field, value, "numbers, strings, lists, mappings and torch classes")


def parse_value(text: str, field: str) -> Any:
    """A ``KEY:VALUE`` pair's value: a Python literal, else YAML, else the string itself.

    ``128`` and ``3e-4`` are numbers, ``True``/``true`` booleans, ``[64, 64]`` a list,
    ``"{'kernel': 'numba'}"`` or ``{kernel: numba}`` a mapping; ``lin_3e-4`` and
    ``dict(net_arch=[64])`` stay strings (read later as a schedule and as zoo expressions).
    """
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
        pass
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        raise fail(field, text, "a Python literal or a YAML value") from None


def parse_pairs(items: list[str] | None, field: str) -> dict[str, Any]:
    """``["n_steps:128", "gamma:0.98"]`` -> ``{"n_steps": 128, "gamma": 0.98}`` (rl-zoo3's form)."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, text = item.partition(":")
        key = key.strip()
        if not sep or not key.isidentifier() or not text.strip():
            raise fail(field, item, "KEY:VALUE pairs, e.g. n_steps:128 or gamma:0.98")
        if key in out:
            raise fail(field, item, f"each key once ({key!r} is given twice)")
        out[key] = parse_value(text, f"{field} {key}")
    return out


class _ZooLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` reading rl-zoo3's ``OrderedDict`` objects; other python tags: None."""


def _ordered_dict(loader: yaml.SafeLoader, node: yaml.Node) -> dict[str, Any]:
    (pairs,) = loader.construct_sequence(node, deep=True)  # type: ignore[arg-type]
    return {str(k): v for k, v in pairs}


_ZooLoader.add_constructor(
    "tag:yaml.org,2002:python/object/apply:collections.OrderedDict", _ordered_dict
)
_ZooLoader.add_multi_constructor("tag:yaml.org,2002:python/", lambda loader, suffix, node: None)


def load_zoo_yaml(path: Path) -> Any:
    """A YAML file rl-zoo3 wrote (``config.yml``, ``args.yml``); ConfigError if unreadable."""
    try:
        return yaml.load(Path(path).read_text(), Loader=_ZooLoader)  # a SafeLoader subclass
    except (OSError, yaml.YAMLError) as err:
        msg = " ".join(str(err).split())
        raise ConfigError(f"model: {path} could not be read ({msg})") from None


def zoo_run_files(model_path: Path) -> tuple[Path, Path] | None:
    """``(args.yml, config.yml)`` of the rl-zoo3 run a model file belongs to, or None.

    ``<run>/<env name>.zip`` has them in ``<run>/<env name>/``; ``best_model.zip`` and
    checkpoints in the one sub-folder of ``<run>/`` that holds an ``args.yml``.
    """
    folder = model_path.parent
    own = folder / model_path.stem / "args.yml"
    if own.is_file():
        return own, own.with_name("config.yml")
    found = sorted(folder.glob("*/args.yml"))
    if len(found) == 1:
        return found[0], found[0].with_name("config.yml")
    return None
