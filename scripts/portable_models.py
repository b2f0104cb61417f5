"""Make a models folder's zips portable and record their SHA-256 in its manifest; or check them.

    python scripts/portable_models.py --runs-root /where/the/runs/were   # rewrite + record
    python scripts/portable_models.py --check                            # exit 1 on a mismatch

For each record of ``<models>/manifest.json`` (``--models``, default ``models/``):

1. A zip whose ``data`` member names an absolute ``tensorboard_log`` under ``--runs-root`` has
   it rewritten to ``<runs>/<the rest>`` (docs/rl.md: ``<runs>`` is the training machine's
   folder of runs), nothing else of the zip changing (``agents.rl.model_files``); an absolute
   path elsewhere is an error.
2. A record without ``model_sha256`` gets the SHA-256 of its (rewritten) model file and, if it
   has statistics (``<seed>.vecnormalize.pkl``), ``vecnormalize_sha256``; a record that has
   them is checked, never overwritten (a changed file stays refused until it is restored or
   trained again).

``--check`` changes nothing: it reports every record whose files do not have its hashes, has
none, or whose zip names an absolute TensorBoard folder. ``scripts/train_baselines.py`` does
both steps itself for the models it writes.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from agents.rl.model_files import (  # noqa: E402
    file_hashes,
    set_tensorboard_log,
    tensorboard_log,
)
from agents.rl.model_loading import stats_paths  # noqa: E402
from agents.rl.run_records import (  # noqa: E402
    MODEL_HASH,
    STATS_HASH,
    model_inside,
    read_manifest_records,
)

#: the placeholder of the training machine's folder of runs (as the manifest's commands)
OUTSIDE = "<runs>"


def portable_tensorboard(value: object, runs_root: Path | None) -> object:
    """``value`` with an absolute folder under ``runs_root`` written ``<runs>/...``.

    Raises SystemExit for another absolute folder (or any, without ``runs_root``).
    """
    if not isinstance(value, str) or not os.path.isabs(value):
        return value
    path = Path(value)
    if runs_root is None or not path.is_relative_to(runs_root):
        raise SystemExit(
            f"tensorboard_log: {value} is not under --runs-root {runs_root}; allowed: "
            "--runs-root the training machine's folder of runs (what <runs> stands for)"
        )
    return f"{OUTSIDE}/{path.relative_to(runs_root).as_posix()}"


def own_statistics(model: Path) -> Path | None:
    """The statistics saved with a model of the folder (the first of ``stats_paths``)."""
    first = stats_paths(model)[0]
    return first if first.is_file() else None


def problems(models: Path, rec: dict) -> list[str]:
    """What ``--check`` reports for one record (empty: its files are as recorded)."""
    model = model_inside(models, rec["model"], "model")
    out = []
    if isinstance(tensorboard_log(model), str) and os.path.isabs(tensorboard_log(model)):
        out.append(f"{rec['model']}: tensorboard_log {tensorboard_log(model)} is absolute")
    if MODEL_HASH not in rec:
        return [*out, f"{rec['model']}: no {MODEL_HASH}"]
    got = file_hashes(model, own_statistics(model))
    for key in (MODEL_HASH, STATS_HASH):
        if rec.get(key) != got.get(key):
            out.append(f"{rec['model']}: {key} {rec.get(key)} != the file's {got.get(key)}")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--models", default=str(ROOT / "models"))
    parser.add_argument("--runs-root", default=None, help="the folder <runs> stands for (absolute)")
    parser.add_argument("--check", action="store_true", help="report only, change nothing")
    args = parser.parse_args()
    models = Path(args.models).resolve()
    manifest_path = models / "manifest.json"
    records = json.loads(manifest_path.read_text())
    read_manifest_records(manifest_path)  # every record checked first
    if args.check:
        found = [p for rec in records for p in problems(models, rec)]
        print("\n".join(found) or f"{len(records)} records: every file as recorded")
        raise SystemExit(1 if found else 0)
    runs_root = None if args.runs_root is None else Path(args.runs_root)
    for rec in records:
        model = model_inside(models, rec["model"], "model")
        old = tensorboard_log(model)
        new = portable_tensorboard(old, runs_root)
        if MODEL_HASH in rec:
            if new != old:
                raise SystemExit(f"{rec['model']}: hashed already; its zip is not rewritten")
            bad = problems(models, rec)
            if bad:
                raise SystemExit("; ".join(bad))
            continue
        set_tensorboard_log(model, new)
        rec.update(file_hashes(model, own_statistics(model)))
    tmp = manifest_path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(records, indent=2))
    os.replace(tmp, manifest_path)
    read_manifest_records(manifest_path)
    print(f"wrote {manifest_path}: {len(records)} records")


if __name__ == "__main__":
    main()
