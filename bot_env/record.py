"""What happened in an episode: the env's :class:`EpisodeRecord`, one row per recorded time.

The env appends a row at every time it observes (the filtering-only prefix included);
:mod:`bot_env.render` draws from a record, also a saved one (:meth:`EpisodeRecord.save`). It
holds the true target states: for scoring and drawing, never for deciding
(``BOTEnv.privileged().episode_record()``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from bot_env.scenario import Scenario, parse_scenario
from bot_env.validation import ConfigError, as_int, fail

RECORD_FORMAT = 1  # version of the .npz layout written by EpisodeRecord.save

#: arrays that are absent (None) in scenarios without TMA
OPTIONAL_FIELDS = ("tma_mean", "tma_cov")
#: arrays added after RECORD_FORMAT 1 was first written: all False when a file lacks them
ADDED_FIELDS = ("tma_reinitialized",)


@dataclass(frozen=True)
class EpisodeRecord:
    """One episode, T recorded times (prefix included) and K targets.

    Attributes
    ----------
    scenario : Scenario
        The scenario the episode ran in (its TL fields come from it).
    seed : int or None
        The seed of the episode's ``reset``.
    time_s : np.ndarray, shape (T,)
        Time since the start (s).
    controlled : np.ndarray of bool, shape (T,)
        True for times reached by a controlled step (the agent chose the move).
    carrier : np.ndarray, shape (T, 3)
        Carrier position (x east, y north, z down), m.
    targets : np.ndarray, shape (T, K, 4)
        True target states (x, vx, y, vy), m and m/s.
    cost : np.ndarray, shape (T,)
        Stage cost (dB).
    cw, cs : np.ndarray, shape (T, K)
        Losses target -> carrier (``C^W``) and carrier -> target (``C^S``), dB.
    detected, counter_detected : np.ndarray of bool, shape (T, K)
        The carrier detects target k; target k detects the carrier.
    tma_mean : np.ndarray, shape (T, K, 5), or None
        TMA estimate (x, vx, y, vy, f0), NaN before the track starts; None without TMA.
    tma_cov : np.ndarray, shape (T, K, 5, 5), or None
        Its covariance, NaN before the track starts; None without TMA.
    requested_action, applied_action : np.ndarray of int, shape (T,)
        The action the agent sent and the one the env applied (-1 at uncontrolled times).
    tma_repaired : np.ndarray of bool, shape (T,)
        The filter's covariance had to be repaired at that time.
    tma_reinitialized : np.ndarray of bool, shape (T, K)
        Target k's track was restarted at that time by the filter's divergence test
        (``info["tma_reinitialized"]``); all False without TMA.
    """

    scenario: Scenario
    seed: int | None
    time_s: np.ndarray
    controlled: np.ndarray
    carrier: np.ndarray
    targets: np.ndarray
    cost: np.ndarray
    cw: np.ndarray
    cs: np.ndarray
    detected: np.ndarray
    counter_detected: np.ndarray
    tma_mean: np.ndarray | None
    tma_cov: np.ndarray | None
    requested_action: np.ndarray
    applied_action: np.ndarray
    tma_repaired: np.ndarray
    tma_reinitialized: np.ndarray

    @property
    def n_times(self) -> int:
        """Number of recorded times T."""
        return int(self.time_s.shape[0])

    @property
    def n_targets(self) -> int:
        """Number of targets K."""
        return int(self.targets.shape[1])

    def controlled_costs(self) -> np.ndarray:
        """Stage costs (dB) of the controlled steps, shape (horizon_steps,) at the end."""
        return self.cost[self.controlled]

    def head(self, n: int) -> EpisodeRecord:
        """The record of the first ``n`` times (1 <= n <= T): the episode as it stood then."""
        n = as_int(n, "n", ge=1, le=self.n_times)
        arrays = {name: getattr(self, name) for name in ARRAY_FIELDS}
        cut = {name: array[:n] for name, array in arrays.items() if array is not None}
        return replace(self, **cut)

    def save(self, path: str | Path) -> Path:
        """Write the record to a ``.npz`` file (arrays, and the scenario as JSON); no pickles."""
        path = Path(path)
        if path.suffix != ".npz":
            raise fail("path", str(path), "a file name ending in .npz")
        if not self.scenario.spec:
            raise ConfigError(
                "record: its scenario has no source mapping (built by hand?); allowed: a "
                "scenario loaded with bot_env.scenario.load_scenario"
            )
        arrays = {
            name: getattr(self, name) for name in ARRAY_FIELDS if getattr(self, name) is not None
        }
        meta = {"format": RECORD_FORMAT, "seed": self.seed, "scenario": self.scenario.spec}
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, meta=np.array(json.dumps(meta)), **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path) -> EpisodeRecord:
        """Read a record written by :meth:`save` (the scenario is validated again)."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                meta = json.loads(str(data["meta"]))
                arrays: dict[str, Any] = {
                    name: (data[name] if name in data.files else None) for name in ARRAY_FIELDS
                }
        except (OSError, ValueError, KeyError) as err:
            raise ConfigError(f"record: {path} is not an episode record ({err})") from None
        if meta.get("format") != RECORD_FORMAT:
            raise fail("record format", meta.get("format"), f"{RECORD_FORMAT}")
        for name in ADDED_FIELDS:  # a file written before the field existed
            if arrays[name] is None and arrays["targets"] is not None:
                arrays[name] = np.zeros(arrays["targets"].shape[:2], dtype=bool)
        missing = [n for n in ARRAY_FIELDS if arrays[n] is None and n not in OPTIONAL_FIELDS]
        if missing:
            raise fail(f"record {path}", f"no arrays {missing}", "a file written by save()")
        return cls(scenario=parse_scenario(meta["scenario"]), seed=meta["seed"], **arrays)


#: the per-time arrays of a record, in the order of :class:`EpisodeRecord`'s fields
ARRAY_FIELDS = tuple(f.name for f in fields(EpisodeRecord) if f.name not in ("scenario", "seed"))


class EpisodeRecorder:
    """Collects an episode's rows while it runs; :meth:`record` stacks them.

    Parameters
    ----------
    scenario : Scenario
        The scenario of the episode.
    seed : int or None
        The seed of the ``reset`` that started it.
    """

    def __init__(self, scenario: Scenario, seed: int | None) -> None:
        self.scenario = scenario
        self.seed = seed
        self._rows: dict[str, list[Any]] = {name: [] for name in ARRAY_FIELDS}

    def __len__(self) -> int:
        return len(self._rows["time_s"])

    def append(self, **row: Any) -> None:
        """Add the row of one recorded time (every name of :data:`ARRAY_FIELDS`)."""
        for name in ARRAY_FIELDS:
            self._rows[name].append(row[name])

    def record(self) -> EpisodeRecord:
        """The episode so far as an :class:`EpisodeRecord` (new arrays; the recorder goes on)."""
        if not len(self):
            raise fail("env", "no recorded time", "an env after reset()")
        stacked: dict[str, Any] = {
            name: None if rows[0] is None else np.array(rows) for name, rows in self._rows.items()
        }
        return EpisodeRecord(scenario=self.scenario, seed=self.seed, **stacked)
