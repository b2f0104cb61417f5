"""Nothing machine-specific in the tracked text files of models/, docs/, configs/, scripts/.

Nor in the ``data`` member (JSON) of the tracked SB3 model zips: SB3 saves the training
machine's ``tensorboard_log`` there, which ``scripts/train_baselines.py`` writes ``<runs>/...``.

A path under the checkout's parent folder (where the training machine keeps its runs, e.g.
``<parent>/runs/...`` or ``<parent>/<checkout>/models/...``) means nothing in another clone:
records name files relative to the repository root, or ``<runs>/...`` for a folder outside it
(docs/rl.md). The parent is computed from this file, so the test holds in a clone anywhere.
"""

from __future__ import annotations

import sqlite3
import subprocess
import tempfile
import zipfile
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


def _text(path: Path) -> tuple[str, str] | None:
    """``(name, text)`` of a tracked file to search: a text file, an SB3 zip's data member."""
    if path.suffix.lower() == ".zip":
        if not zipfile.is_zipfile(path):
            return None
        with zipfile.ZipFile(path) as zf:
            if "data" not in zf.namelist():
                return None
            return "(data)", zf.read("data").decode("utf-8", errors="replace")
    if path.suffix.lower() in BINARY:
        return None
    try:
        return "", path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        return None


def _offenders(root: Path, parent: Path) -> list[str]:
    """``file:line: text`` of each line of the text files (and the zips' JSON ``data``
    members) naming a path under ``parent``."""
    needle = str(parent).rstrip("/") + "/"
    out = []
    for path in _tracked(root):
        found = _text(path) if path.is_file() else None
        if found is None:
            continue
        member, text = found
        for number, line in enumerate(text.splitlines(), start=1):
            at = line.find(needle)
            if at >= 0:
                out.append(
                    f"{path.relative_to(root)}{member}:{number}: "
                    f"...{line[max(0, at - 40) : at + 80]}"
                )
    return out


def _db_offenders(root: Path, parent: Path) -> list[str]:
    """``file: table key: text`` of each attribute of the tracked studies naming such a path.

    The attributes of an Optuna study (``study.db``: its sessions' commands, the trials'
    records) are JSON text in SQLite tables that :func:`_offenders` does not read.
    """
    needle = str(parent).rstrip("/") + "/"
    out = []
    for path in _tracked(root):
        if path.suffix != ".db":
            continue
        with sqlite3.connect(f"file:{path}?mode=ro", uri=True) as con:
            for table in ("study_user_attributes", "trial_user_attributes"):
                rows = con.execute(f'SELECT "key", value_json FROM {table}').fetchall()
                for key, value in rows:
                    at = value.find(needle)
                    if at >= 0:
                        out.append(
                            f"{path.relative_to(root)}: {table} {key}: "
                            f"...{value[max(0, at - 40) : at + 80]}"
                        )
    return out


def _machine_parent() -> Path:
    """The checkout's parent folder, or the checkout itself when that parent is shared."""
    parent = Path(__file__).resolve().parents[1].parent
    shared = {Path(parent.anchor), Path("/tmp"), Path(tempfile.gettempdir()).resolve()}
    if parent in shared | {Path.home().resolve()}:  # the docs' examples say /tmp/...
        return ROOT  # a shared parent: still no path into this checkout (never a skip)
    return parent


def test_tracked_studies_name_no_path_of_the_training_machine():
    parent = _machine_parent()
    assert any(p.suffix == ".db" for p in _tracked(ROOT))  # docs/tuning's studies are read
    offenders = _db_offenders(ROOT, parent)
    assert not offenders, f"{len(offenders)} absolute path(s) under {parent}:\n" + "\n".join(
        offenders
    )


def test_tracked_text_files_name_no_path_of_the_training_machine():
    parent = _machine_parent()
    offenders = _offenders(ROOT, parent)
    assert not offenders, f"{len(offenders)} absolute path(s) under {parent}:\n" + "\n".join(
        offenders
    )


def test_the_check_finds_a_path_under_the_parent(tmp_path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "a.json").write_text(f'{{"out": "x"}}\n{{"out": "{tmp_path}/runs/x"}}\n')
    (tmp_path / "docs" / "b.zip").write_bytes(f"{tmp_path}/runs".encode())  # not a zip
    with zipfile.ZipFile(tmp_path / "docs" / "c.zip", "w") as zf:  # as SB3 saves a model
        zf.writestr("data", f'{{\n    "tensorboard_log": "{tmp_path}/runs/tb"\n}}')
        zf.writestr("policy.pth", f"{tmp_path}/runs".encode())  # a binary member: not read
    assert _offenders(tmp_path, tmp_path) == [
        f'docs/a.json:2: ...{{"out": "{tmp_path}/runs/x"}}',
        f'docs/c.zip(data):2: ...    "tensorboard_log": "{tmp_path}/runs/tb"',
    ]
