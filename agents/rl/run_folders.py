"""The folders of training runs: ``<out_root>/<algo>/<env>/<seed>[_<k>]/``, never reused.

:func:`run_folder` is the folder of a run's seeds; :func:`new_run_dir` creates a new run's
folder, ``<seed>/`` for the seed's first run, then ``<seed>_2/``, ``<seed>_3/``, ...
"""

from __future__ import annotations

import re
from pathlib import Path

_RUN_ID = re.compile(r"(\d+)(?:_(\d+))?")


def run_folder(out_root: str | Path, algo: str, env_id: str) -> Path:
    """``<out_root>/<algo>/<env>/``: the folder of a run's seeds (``/`` in the id as ``_``)."""
    return Path(out_root) / algo / env_id.replace("/", "_")


def new_run_dir(out_root: str | Path, algo: str, env_id: str, seed: int) -> Path:
    """A new, empty run folder for ``seed``: never one a run already has.

    ``<seed>/`` for the seed's first run (the layout of every earlier ``bot train``), then
    ``<seed>_2/``, ``<seed>_3/``, ...: one more than the largest taken (as rl-zoo3 numbers
    ``<env>_<k>``). Created here (``mkdir`` without ``exist_ok``), so two runs started at once
    never share a folder.
    """
    parent = run_folder(out_root, algo, env_id)
    parent.mkdir(parents=True, exist_ok=True)
    while True:
        taken = [0]
        for p in parent.iterdir():
            m = _RUN_ID.fullmatch(p.name)
            if m and int(m.group(1)) == seed:
                taken.append(int(m.group(2) or 1))
        k = max(taken) + 1
        path = parent / (str(seed) if k == 1 else f"{seed}_{k}")
        try:
            path.mkdir()
        except FileExistsError:  # another run took it: look again
            continue
        return path
