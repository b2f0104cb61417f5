"""Griffe extension for the API reference: Sphinx roles in docstrings shown as code.

The docstrings of ``bot_env`` and ``agents`` name other objects the Sphinx way,
``:class:`~bot_env.mission.Mission```, ``:func:`batched_info```, which Markdown would show as
the role's name followed by the code. This extension (mkdocs.yml:
``handlers.python.options.extensions``) rewrites each role to the code alone before
mkdocstrings renders the docstring: ``Mission`` for a ``~``-prefixed target (its last
component, as Sphinx shows it), the target as written otherwise, the title of a
``title <target>`` role. The source files are not changed.
"""

from __future__ import annotations

import re
from typing import Any

import griffe

#: a Sphinx Python-domain role with its target: ``:class:`~a.b.C```, ``:py:func:`f```
ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|data|attr|obj|exc|const):`(?P<target>[^`]+)`")


def show_role(match: re.Match[str]) -> str:
    """The code span that replaces one role."""
    target = match.group("target").strip()
    titled = re.fullmatch(r"(?P<title>.+?)\s*<(?P<ref>[^>]+)>", target)
    if titled:
        return f"`{titled.group('title')}`"
    if target.startswith("~"):
        return f"`{target[1:].split('.')[-1]}`"
    return f"`{target.lstrip('.')}`"


def strip_roles(text: str) -> str:
    """``text`` with every Sphinx role replaced by its code span."""
    return ROLE.sub(show_role, text)


class SphinxRoles(griffe.Extension):
    """Rewrite the Sphinx roles of every loaded object's docstring."""

    def on_instance(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        """Griffe event: an object was loaded (its docstring, if any, is rewritten)."""
        if obj.docstring is not None:
            obj.docstring.value = strip_roles(obj.docstring.value)
