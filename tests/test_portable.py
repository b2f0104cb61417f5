"""Nothing machine-specific in the tracked text files of models/, docs/, configs/, scripts/.

A path under the checkout's parent folder (where the training machine keeps its runs, e.g.
``<parent>/runs/...`` or ``<parent>/<checkout>/models/...``) means nothing in another clone:
records name files relative to the repository root, or ``<runs>/...`` for a folder outside it
(docs/rl.md). The parent is computed from this file, so the test holds in a clone anywhere.
"""

from __future__ import annotations

import subprocess
import tempfile
from pathlib import Path

from helpers import ROOT

FOLDERS = ("models", "docs", "configs", "scripts")
#: binary files (models, studies, figures, arrays): not read
BINARY = {".zip", ".db", ".png", ".gif", ".jpg", ".jpeg", ".npz", ".npy", ".pkl", ".pdf"}


def _tracked(root: Path) -> list[Path]:
    """The files of :data:`FOLDERS` that git tracks (every file there without git)."""
    try:
        done = subprocess.run(
            ["git", "-C", str(root), "ls-files", "-z", "--", *FOLDERS],
            capture_output=True,
            text=True,
            check=True,
        )
    except (OSError, subprocess.CalledProcessError):
        return sorted(p for f in FOLDERS for p in (root / f).rglob("*") if p.is_file())
    return [root / name for name in done.stdout.split("\0") if name]


def _offenders(root: Path, parent: Path) -> list[str]:
    """``file:line: text`` of each line of the text files naming a path under ``parent``."""
    needle = str(parent).rstrip("/") + "/"
    out = []
    for path in _tracked(root):
        if path.suffix.lower() in BINARY or not path.is_file():
            continue
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        for number, line in enumerate(text.splitlines(), start=1):
            at = line.find(needle)
            if at >= 0:
                out.append(
                    f"{path.relative_to(root)}:{number}: ...{line[max(0, at - 40) : at + 80]}"
                )
    return out


def test_tracked_text_files_name_no_path_of_the_training_machine():
    parent = Path(__file__).resolve().parents[1].parent
    shared = {Path(parent.anchor), Path("/tmp"), Path(tempfile.gettempdir()).resolve()}
    if parent in shared | {Path.home().resolve()}:  # the docs' examples say /tmp/...
        parent = ROOT  # a shared parent: still no path into this checkout (never a skip)
    offenders = _offenders(ROOT, parent)
    assert not offenders, f"{len(offenders)} absolute path(s) under {parent}:\n" + "\n".join(
        offenders
    )


def test_the_check_finds_a_path_under_the_parent(tmp_path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "a.json").write_text(f'{{"out": "x"}}\n{{"out": "{tmp_path}/runs/x"}}\n')
    (tmp_path / "docs" / "b.zip").write_bytes(f"{tmp_path}/runs".encode())
    assert _offenders(tmp_path, tmp_path) == [f'docs/a.json:2: ...{{"out": "{tmp_path}/runs/x"}}']
