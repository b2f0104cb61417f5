"""MkDocs hook: links from a page to files outside ``docs/`` (``configs/``, ``scripts/``, ...).

On GitHub a page's relative link such as ``[paper.yaml](../configs/experiments/paper.yaml)``
opens the file; in the site the file is not there, and ``mkdocs build --strict`` fails on the
link. Before MkDocs checks a page's links, this hook rewrites every relative link whose target
lies outside ``docs_dir`` but inside the repository:

* with ``repo_url`` set in mkdocs.yml, to the file on the host
  (``{repo_url}/blob/{extra.repo_branch or "main"}/{path}``);
* without it (this project's default: the site is built locally, not hosted), to the link's
  text followed by the repository path as code, ``paper.yaml (`configs/experiments/paper.yaml`)``
  (the path alone when the text already is it).

A target that does not exist in the repository is a warning (so a strict build fails), as a
broken link inside ``docs/`` is. Links in fenced code blocks and code spans are left alone;
links within ``docs/`` are MkDocs' own business (checked with their anchors, mkdocs.yml's
``validation``).
"""

from __future__ import annotations

import posixpath
import re
from pathlib import Path
from typing import Any

from mkdocs.plugins import get_plugin_logger

log = get_plugin_logger("repo_links")

#: an inline link or image: ``[text](target "title")``; text may span lines
LINK = re.compile(
    r"(?P<bang>!?)\[(?P<text>[^\]]*)\]\((?P<target>[^()\s]+)(?P<title>\s+\"[^\"]*\")?\)"
)
#: a code span (backticks of one run length around its content)
CODE_SPAN = re.compile(r"(?<!`)(`+)(?!`).*?(?<!`)\1(?!`)", re.DOTALL)
#: the opening or closing line of a fenced code block
FENCE = re.compile(r"^\s*(```|~~~)")
#: a URL scheme (http:, mailto:, ...): not a relative link
SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")


def _prose_chunks(markdown: str) -> list[tuple[bool, str]]:
    """``markdown`` cut into (is_prose, text) pieces: fenced code blocks are not prose."""
    chunks: list[tuple[bool, str]] = []
    current: list[str] = []
    fence: str | None = None
    for line in markdown.splitlines(keepends=True):
        match = FENCE.match(line)
        if fence is None and match:
            chunks.append((True, "".join(current)))
            current, fence = [line], match.group(1)
        elif fence is not None and match and match.group(1) == fence:
            current.append(line)
            chunks.append((False, "".join(current)))
            current, fence = [], None
        else:
            current.append(line)
    chunks.append((fence is None, "".join(current)))
    return chunks


def outside_target(target: str, page_uri: str, docs_dir: Path, root: Path) -> str | None:
    """The repository path of a link's target outside ``docs_dir``, or None.

    Parameters
    ----------
    target : str
        The link's target as written (a relative path, optionally with ``#anchor``).
    page_uri : str
        The page's path inside ``docs_dir``, with forward slashes (``"rl.md"``).
    docs_dir, root : Path
        The documentation folder and the repository root (the folder of mkdocs.yml).

    Returns
    -------
    str or None
        The target's path relative to ``root`` (forward slashes, anchor kept), or None for a
        URL, an absolute path, a bare anchor, a target inside ``docs_dir`` or outside ``root``.
    """
    if SCHEME.match(target) or target.startswith(("/", "#")):
        return None
    path, _, anchor = target.partition("#")
    docs_rel = posixpath.relpath(docs_dir.resolve().as_posix(), root.resolve().as_posix())
    joined = posixpath.normpath(posixpath.join(docs_rel, posixpath.dirname(page_uri), path))
    if joined == docs_rel or joined.startswith(docs_rel + "/"):
        return None
    if joined == ".." or joined.startswith("../"):
        return None
    return joined + (f"#{anchor}" if anchor else "")


def rewrite_links(
    markdown: str,
    page_uri: str,
    docs_dir: Path,
    root: Path,
    repo_url: str | None = None,
    branch: str = "main",
) -> tuple[str, list[str]]:
    """``markdown`` with its links to repository files outside ``docs_dir`` rewritten.

    Parameters
    ----------
    markdown : str
        A page's Markdown source.
    page_uri, docs_dir, root
        As for :func:`outside_target`.
    repo_url : str, optional
        The repository's web address; None writes the repository path as code text.
    branch : str
        The branch of the host's file links.

    Returns
    -------
    markdown : str
        The rewritten source.
    missing : list of str
        Repository paths that were linked but do not exist.
    """
    missing: list[str] = []

    def replace(match: re.Match[str]) -> str:
        repo_path = outside_target(match.group("target"), page_uri, docs_dir, root)
        if repo_path is None:
            return match.group(0)
        file_path = repo_path.partition("#")[0]
        if not (root / file_path).exists():
            missing.append(file_path)
        text = match.group("text")
        if repo_url:
            url = f"{repo_url.rstrip('/')}/blob/{branch}/{repo_path}"
            return f"{match.group('bang')}[{text}]({url}{match.group('title') or ''})"
        shown = f"`{file_path}`"
        if not text.strip() or file_path in text:
            return text if text.strip() else shown
        return f"{text} ({shown})"

    out = []
    for is_prose, chunk in _prose_chunks(markdown):
        if not is_prose:
            out.append(chunk)
            continue
        spans = [m.span() for m in CODE_SPAN.finditer(chunk)]
        pieces, last = [], 0
        for match in LINK.finditer(chunk):
            start = match.start()
            if any(a <= start < b for a, b in spans):
                continue
            pieces += [chunk[last:start], replace(match)]
            last = match.end()
        out.append("".join([*pieces, chunk[last:]]))
    return "".join(out), missing


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    """MkDocs event: rewrite the page's links to files outside ``docs_dir``."""
    root = Path(config.config_file_path).resolve().parent
    branch = str(config.extra.get("repo_branch", "main"))
    text, missing = rewrite_links(
        markdown, page.file.src_uri, Path(config.docs_dir), root, config.repo_url, branch
    )
    for path in missing:
        log.warning(f"Doc file '{page.file.src_uri}' links to '{path}', not in the repository")
    return text
