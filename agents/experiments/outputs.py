"""Where the ``bot`` commands write: paths checked before any work, run folders kept whole.

:func:`check_out_dir` and :func:`check_out_file` check an output path before anything runs
(creating nothing): a bad path is a one-line :class:`~bot_env.validation.ConfigError`, never an
``OSError`` after minutes of work. ``bot eval`` and ``bot compare`` write into a *run folder*
(:class:`RunFolder`, docs/method.md): ``run.json`` (the settings) and ``episodes.jsonl`` (one
:class:`~agents.experiments.evaluation.EpisodeResult` per line, as each episode finishes).
"""

from __future__ import annotations

import fnmatch
import json
import os
import tempfile
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from agents.experiments.evaluation import EpisodeKey, EpisodeResult
from bot_env.validation import ConfigError, fail

RUN_FILE = "run.json"
EPISODES_FILE = "episodes.jsonl"

# every file `bot eval` and `bot compare` write in their folder (tested against real runs);
# `--overwrite` deletes these and only these
OUTPUT_PATTERNS = (
    RUN_FILE,
    EPISODES_FILE,
    "episodes.csv",
    "episodes.json",
    "summary.json",
    "summary.md",
    "report.md",
    "report.html",
    "episodes_rl_models.json",
    "summary_rl_models.json",
    "episode_*.png",
    "episode_*.gif",
    "regret_*.png",
    "learning_*.png",
)


def _nearest_existing(path: Path) -> Path:
    """``path`` or its closest ancestor that exists."""
    for p in (path, *path.parents):
        if p.exists():
            return p
    return Path(".")  # pragma: no cover - a relative path's last parent "." exists


def _check_folder(folder: Path, shown: Path, field: str, allowed: str) -> None:
    """``folder`` is a writable directory, or can be created as one (a probe dir is made)."""
    existing = _nearest_existing(folder)
    if not existing.is_dir():
        raise ConfigError(
            f"{field}: got {str(shown)!r}, but {existing} is a file, not a folder; "
            f"allowed: {allowed}"
        )
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".bot-probe-", dir=existing))
    except OSError as err:
        why = err.strerror or type(err).__name__
        raise ConfigError(
            f"{field}: got {str(shown)!r}, which cannot be written: {existing} is not writable "
            f"({why}); allowed: {allowed}"
        ) from None


def check_out_dir(path: str | Path, field: str = "out") -> Path:
    """Check that the folder ``path`` is writable or can be created; returns it as a Path.

    Parameters
    ----------
    path : str or Path
    field : str
        The option named in the error (``out`` for ``--out``).

    Raises
    ------
    ConfigError
        If ``path`` is or lies under a file, or its nearest existing folder cannot be written.
    """
    path = Path(path)
    _check_folder(path, path, field, "a folder path that can be created and written")
    return path


def check_out_file(path: str | Path, suffixes: Iterable[str], field: str = "out") -> Path:
    """Check that the file ``path`` can be written (its folder may be created); returns it.

    Parameters
    ----------
    path : str or Path
    suffixes : iterable of str
        The allowed suffixes, lower case with the dot (``".png"``); compared case-blind.
    field : str
        The option named in the error.

    Raises
    ------
    ConfigError
        For another suffix, a folder or read-only file, or a folder that cannot be written.
    """
    path = Path(path)
    allowed = sorted({s.lower() for s in suffixes})
    if path.suffix.lower() not in allowed:
        raise fail(field, str(path), f"a file name ending in one of {allowed}")
    if path.is_dir():
        raise ConfigError(
            f"{field}: got {str(path)!r}, an existing folder; allowed: a file name in a folder"
        )
    if path.exists() and not os.access(path, os.W_OK):
        raise ConfigError(
            f"{field}: got {str(path)!r}, an existing file that is not writable; allowed: a "
            "file that can be written"
        )
    _check_folder(path.parent, path, field, "a file in a folder that can be created and written")
    return path


def model_digests(specs: Iterable[Any]) -> dict[str, str]:
    """SHA-256 of the model file of each RL agent spec (``ALGO:PATH`` or mapping with a path)."""
    from agents.registry import parse_agent_spec
    from agents.rl.model_files import sha256_file

    out = {}
    for spec in specs:
        parsed = parse_agent_spec(spec)
        if parsed.is_rl and parsed.path is not None and Path(parsed.path).is_file():
            out[parsed.path] = sha256_file(parsed.path)
    return out


def result_key(result: EpisodeResult) -> EpisodeKey:
    """``(env id, agent label, seed)``: what identifies an episode of a run."""
    return (result.env_id, result.agent, int(result.seed))


def read_episodes(
    path: Path, *, repair: bool = True, field: str = "resume"
) -> dict[EpisodeKey, EpisodeResult]:
    """The episodes of an ``episodes.jsonl``; a last line cut by a crash is dropped.

    ``repair`` also cuts that line from the file (a resumed run appends after it). ``field``
    is the option named in the ConfigError for a complete line that is not an episode.
    """
    if not path.exists():
        return {}
    data = path.read_bytes()
    end = data.rfind(b"\n") + 1
    if end < len(data) and repair:  # the run stopped while writing this line: forget it
        with open(path, "r+b") as fh:
            fh.truncate(end)
    names = {f.name for f in fields(EpisodeResult)}
    done: dict[EpisodeKey, EpisodeResult] = {}
    for i, line in enumerate(data[:end].decode().splitlines(), 1):
        if not line.strip():
            continue
        try:
            d = json.loads(line)
            if not isinstance(d, dict) or set(d) != names:
                raise ValueError(f"the keys of an episode result, {sorted(names)}")
            result = EpisodeResult(**d)
        except (ValueError, TypeError) as err:
            raise ConfigError(
                f"{field}: {path} line {i} is not an episode result ({err}); allowed: the file "
                "as the run wrote it" + (", or --overwrite to start afresh" if repair else "")
            ) from None
        done[result_key(result)] = result
    return done


def normal_json(settings: Mapping[str, Any]) -> dict[str, Any]:
    """The settings as JSON reads them back (tuples as lists, paths as strings)."""
    return dict(json.loads(json.dumps(dict(settings), sort_keys=True, default=str)))


def _short(value: Any, n: int = 80) -> str:
    text = json.dumps(value, sort_keys=True, default=str)
    return text if len(text) <= n else text[: n - 3] + "..."


@dataclass
class RunFolder:
    """The output folder of one ``bot eval`` / ``bot compare`` run (:func:`open_run_folder`)."""

    path: Path
    overwrite: bool = False
    resume: bool = False
    field: str = "out"

    @property
    def episodes_file(self) -> Path:
        """``episodes.jsonl`` of the folder."""
        return self.path / EPISODES_FILE

    def start(self, settings: Mapping[str, Any]) -> dict[EpisodeKey, EpisodeResult]:
        """Prepare the folder for a run of ``settings``; the episodes already finished.

        A fresh run (``overwrite``: the previous outputs deleted first) writes ``run.json`` and
        an empty ``episodes.jsonl``; a resumed run checks the settings and reads the episodes.

        Raises
        ------
        ConfigError
            For other settings than the resumed run's, a bad line or an unwritable folder.
        """
        settings = normal_json(settings)
        run_file = self.path / RUN_FILE
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            if self.resume and run_file.exists():
                self._check_same(run_file, settings)
                done = read_episodes(self.episodes_file)
                print(f"resuming {self.path}: {len(done)} finished episodes in {EPISODES_FILE}")
                self._update_run_file(lambda data: _add_session(data, len(done)))
                return done
            if self.overwrite:
                removed = remove_outputs(self.path)
                kept = sorted(p.name for p in self.path.iterdir())
                print(
                    f"--overwrite: removed {len(removed)} files of a previous run from "
                    f"{self.path}" + (f" (left alone: {', '.join(kept)})" if kept else "")
                )
            run_file.write_text(json.dumps({"settings": settings}, indent=2, sort_keys=True))
            self._update_run_file(lambda data: _add_session(data, 0))
            self.episodes_file.write_text("")
        except OSError as err:
            raise ConfigError(
                f"{self.field}: got {str(self.path)!r}, which cannot be written "
                f"({err.strerror or err}); allowed: a folder that can be created and written"
            ) from None
        return {}

    def _check_same(self, run_file: Path, settings: dict[str, Any]) -> None:
        try:
            stored = json.loads(run_file.read_text())["settings"]
        except (ValueError, KeyError, TypeError):
            raise ConfigError(
                f"resume: {run_file} is not the settings file of a run; allowed: the folder of "
                "an interrupted run, or --overwrite to start afresh"
            ) from None
        if stored == settings:
            return
        keys = sorted(set(stored) | set(settings))
        diff = "; ".join(
            f"{k} was {_short(stored.get(k))}, now {_short(settings.get(k))}"
            for k in keys
            if stored.get(k) != settings.get(k)
        )
        raise ConfigError(
            f"resume: {self.path} holds another run ({diff}); allowed: the same command and "
            "settings as that run, --overwrite to start afresh, or another --out"
        )

    def _update_run_file(self, change: Callable[[dict[str, Any]], None]) -> None:
        """Rewrite ``run.json`` with ``change(data)`` applied (the settings stay as they are)."""
        run_file = self.path / RUN_FILE
        data = json.loads(run_file.read_text())
        change(data)
        run_file.write_text(json.dumps(data, indent=2, sort_keys=True))

    def finish_session(self, elapsed_s: float, episodes_run: int) -> None:
        """Record the wall time (s) and the episodes run of this session in ``run.json``."""

        def finish(data: dict[str, Any]) -> None:
            last = data["sessions"][-1]
            last.update(elapsed_s=round(float(elapsed_s), 1), episodes_run=episodes_run)

        self._update_run_file(finish)

    def sessions(self) -> list[dict[str, Any]]:
        """The run's sessions (``run.json``): a fresh start, then each ``--resume``, in order.

        Each has ``started_utc``, ``episodes_at_start`` and, once finished, ``elapsed_s`` and
        ``episodes_run``; a run folder written before sessions were recorded has none.
        """
        run_file = self.path / RUN_FILE
        if not run_file.exists():
            return []
        return list(json.loads(run_file.read_text()).get("sessions", []))

    def reuse_records(self) -> list[dict[str, Any]]:
        """What earlier runs' episodes this folder took (``run.json``'s ``reused`` list)."""
        run_file = self.path / RUN_FILE
        if not run_file.exists():
            return []
        return list(json.loads(run_file.read_text()).get("reused", []))

    def add_reuse_record(self, record: Mapping[str, Any]) -> None:
        """Append ``record`` to ``run.json``'s ``reused`` list (the settings stay as they are)."""

        def add(data: dict[str, Any]) -> None:
            data["reused"] = [*data.get("reused", []), normal_json(record)]

        self._update_run_file(add)

    def record(self, results: Sequence[EpisodeResult]) -> None:
        """Append finished episodes to ``episodes.jsonl``, flushed and synced to disk."""
        if not results:
            return
        with open(self.episodes_file, "a") as fh:
            for r in results:
                fh.write(json.dumps(asdict(r)) + "\n")
            fh.flush()
            os.fsync(fh.fileno())


def _add_session(data: dict[str, Any], episodes_at_start: int) -> None:
    """Append a session that starts now with ``episodes_at_start`` episodes already done."""
    started = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    session = {"started_utc": started, "episodes_at_start": episodes_at_start}
    data["sessions"] = [*data.get("sessions", []), session]


def sessions_sentence(sessions: Sequence[Mapping[str, Any]], elapsed_s: float) -> str:
    """The report header's account of how the run was made: one session, or resumed ones.

    ``elapsed_s`` is this session's wall time, used when the folder has no session record.
    """
    if not sessions:
        return f"{elapsed_s:.0f} s of wall time in this session (earlier sessions not recorded)"
    times = [float(s.get("elapsed_s", 0.0)) for s in sessions]
    if len(sessions) == 1:
        return f"{times[0]:.0f} s wall time in one session (not resumed)"
    parts = " + ".join(f"{t:.0f} s" for t in times)
    return (
        f"{sum(times):.0f} s wall time in {len(sessions)} sessions ({parts}: started, then "
        f"resumed {len(sessions) - 1} time(s) with --resume)"
    )


def remove_outputs(folder: Path) -> list[str]:
    """Delete the files of ``folder`` (top level) matching :data:`OUTPUT_PATTERNS`; their names."""
    removed = []
    for p in sorted(folder.iterdir()):
        if p.is_file() and any(fnmatch.fnmatchcase(p.name, pat) for pat in OUTPUT_PATTERNS):
            p.unlink()
            removed.append(p.name)
    return removed


def open_run_folder(
    path: str | Path, *, overwrite: bool = False, resume: bool = False, field: str = "out"
) -> RunFolder:
    """Check an output folder before any work; creates nothing (see :meth:`RunFolder.start`).

    Parameters
    ----------
    path : str or Path
        The folder (``--out``).
    overwrite, resume : bool
        ``--overwrite`` and ``--resume`` (not both).
    field : str
        The option named in the errors.

    Raises
    ------
    ConfigError
        For both flags, a path that cannot be written, a folder that is not empty without
        either flag, or ``resume`` of a non-empty folder without ``run.json``.
    """
    if overwrite and resume:
        raise ConfigError(
            "overwrite: got --overwrite with --resume; allowed: one of them (--overwrite starts "
            "afresh, --resume finishes an interrupted run)"
        )
    path = check_out_dir(path, field)
    entries = sorted(p.name for p in path.iterdir()) if path.is_dir() else []
    if entries and not (overwrite or resume):
        listed = ", ".join(entries[:5]) + (", ..." if len(entries) > 5 else "")
        raise ConfigError(
            f"{field}: got {str(path)!r}, a folder that is not empty ({len(entries)} entries: "
            f"{listed}); allowed: a new or empty folder, --overwrite (delete the files a "
            "previous run wrote there, then run) or --resume (finish an interrupted run)"
        )
    if entries and resume and not (path / RUN_FILE).is_file():
        raise ConfigError(
            f"resume: {path} has no {RUN_FILE}, so it is not the folder of an interrupted run "
            "(runs record their settings there); allowed: such a folder, or --overwrite to "
            "start afresh"
        )
    return RunFolder(path, overwrite=overwrite, resume=resume, field=field)
