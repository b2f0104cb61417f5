"""A report as a list of blocks, written both as Markdown and as a self-contained HTML page.

Blocks are plain tuples so a report is data: ``("h1" | "h2" | "h3", text)``, ``("p", text)``
(inline Markdown: `code`, **bold**, [links](url)), ``("table", header, rows)`` with rows of
strings, ``("img", path, caption)`` with a path relative to the report's folder, and
``("pre", text)``.
"""

from __future__ import annotations

import html
import re
from collections.abc import Sequence
from pathlib import Path

Block = tuple

_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1200px; margin: 2em auto; padding: 0 1em;
       color: #222; line-height: 1.45; }
table { border-collapse: collapse; font-size: 0.85em; margin: 1em 0; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.5em; text-align: right; }
th:first-child, td:first-child, th:nth-child(2), td:nth-child(2) { text-align: left; }
thead { background: #f2f2f2; }
img { max-width: 100%; border: 1px solid #eee; }
figure { margin: 1em 0; }
figcaption { font-size: 0.85em; color: #555; }
code, pre { background: #f6f6f6; }
pre { padding: 0.5em; overflow-x: auto; }
"""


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
            header, rows = block[1], block[2]
            out.append("| " + " | ".join(header) + " |")
            out.append("|" + "---|" * len(header))
            out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
            out.append("")
        elif kind == "img":
            out += [f"![{Path(block[1]).stem}]({block[1]})", "", f"*{block[2]}*", ""]
        else:
            raise ValueError(f"report block: got {kind!r}; allowed: h1-h3, p, pre, table, img")
    return "\n".join(out)


def _inline_html(text: str) -> str:
    text = html.escape(text, quote=False)
    text = re.sub(r"`([^`]+)`", r"<code>\1</code>", text)
    text = re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", text)
    return re.sub(r"\[([^\]]+)\]\(([^)]+)\)", r'<a href="\2">\1</a>', text)


def to_html(blocks: Sequence[Block], title: str) -> str:
    """The blocks as one HTML page (images referenced by relative path)."""
    body: list[str] = []
    for block in blocks:
        kind = block[0]
        if kind in ("h1", "h2", "h3"):
            body.append(f"<{kind}>{_inline_html(block[1])}</{kind}>")
        elif kind == "p":
            body.append(f"<p>{_inline_html(block[1])}</p>")
        elif kind == "pre":
            body.append(f"<pre>{html.escape(block[1])}</pre>")
        elif kind == "table":
            head = "".join(f"<th>{_inline_html(h)}</th>" for h in block[1])
            rows = "".join(
                "<tr>" + "".join(f"<td>{_inline_html(str(c))}</td>" for c in row) + "</tr>"
                for row in block[2]
            )
            body.append(f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
        elif kind == "img":
            src, alt, cap = html.escape(block[1]), html.escape(Path(block[1]).stem), block[2]
            body.append(
                f'<figure><img src="{src}" alt="{alt}">'
                f"<figcaption>{_inline_html(cap)}</figcaption></figure>"
            )
        else:
            raise ValueError(f"report block: got {kind!r}; allowed: h1-h3, p, pre, table, img")
    return (
        f"<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>{html.escape(title)}"
        f"</title><style>{_STYLE}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n"
    )


def write_report(blocks: Sequence[Block], out: Path, title: str, stem: str = "report") -> Path:
    """Write ``<stem>.md`` and ``<stem>.html`` in ``out``; returns the Markdown path."""
    out.mkdir(parents=True, exist_ok=True)
    md = out / f"{stem}.md"
    md.write_text(to_markdown(blocks))
    (out / f"{stem}.html").write_text(to_html(blocks, title))
    return md
