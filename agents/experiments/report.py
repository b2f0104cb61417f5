"""A report as a list of blocks, written both as Markdown and as a self-contained HTML page.

Blocks are plain tuples: ``("h1" | "h2" | "h3", text)``, ``("p", text)`` (inline Markdown),
``("table", header, rows)`` with rows of strings, ``("img", path, caption)`` with a path
relative to the report's folder, and ``("pre", text)``. The HTML page is the Markdown rendered
by Python-Markdown, so the two files cannot say different things.
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from pathlib import Path

import markdown
from tabulate import tabulate

Block = tuple

_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1200px; margin: 2em auto; padding: 0 1em;
       color: #222; line-height: 1.45; }
table { border-collapse: collapse; font-size: 0.85em; margin: 1em 0; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.5em; text-align: right; }
th:first-child, td:first-child, th:nth-child(2), td:nth-child(2) { text-align: left; }
thead { background: #f2f2f2; }
img { max-width: 100%; border: 1px solid #eee; }
p:has(> img) + p > em { font-size: 0.85em; color: #555; }
code, pre { background: #f6f6f6; }
pre { padding: 0.5em; overflow-x: auto; }
"""


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A GitHub-flavoured Markdown table; cells are written as given (``str`` of each)."""
    return tabulate(
        [[str(c) for c in row] for row in rows], list(header), "github", disable_numparse=True
    )


def to_markdown(blocks: Sequence[Block]) -> str:
    """The blocks as Markdown (GitHub flavour)."""
    out: list[str] = []
    for block in blocks:
        kind = block[0]
        if kind in ("h1", "h2", "h3"):
            out += ["#" * int(kind[1]) + " " + block[1], ""]
        elif kind == "p":
            out += [block[1], ""]
        elif kind == "pre":
            out += ["```", block[1].rstrip("\n"), "```", ""]
        elif kind == "table":
            out += [markdown_table(block[1], block[2]), ""]
        elif kind == "img":
            out += [f"![{Path(block[1]).stem}]({block[1]})", "", f"*{block[2]}*", ""]
        else:
            raise ValueError(f"report block: got {kind!r}; allowed: h1-h3, p, pre, table, img")
    return "\n".join(out)


def to_html(blocks: Sequence[Block], title: str) -> str:
    """The blocks as one HTML page (images referenced by relative path)."""
    body = markdown.markdown(to_markdown(blocks), extensions=["tables", "fenced_code"])
    return (
        f"<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>{html.escape(title)}"
        f"</title><style>{_STYLE}</style></head><body>\n{body}\n</body></html>\n"
    )


def write_report(blocks: Sequence[Block], out: Path, title: str, stem: str = "report") -> Path:
    """Write ``<stem>.md`` and ``<stem>.html`` in ``out``; returns the Markdown path."""
    out.mkdir(parents=True, exist_ok=True)
    md = out / f"{stem}.md"
    md.write_text(to_markdown(blocks))
    (out / f"{stem}.html").write_text(to_html(blocks, title))
    return md
