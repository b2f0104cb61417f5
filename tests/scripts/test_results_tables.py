"""The published results tables are what scripts/results_tables.py makes of the summary.

README.md and docs/results.md hold their generated tables between ``<!-- begin
results_tables.py FLAGS -->`` and ``<!-- end results_tables.py -->``; every such table must be
the script's table of the published summary with those flags, whatever the summary holds (after
a new run: ``python scripts/results_tables.py --write``). A table of the script's shape (an
``| agent |`` header) outside the markers fails too, so a table pasted by hand cannot drift.
"""

from __future__ import annotations

import importlib.util
import json
import re
import subprocess
import sys

import pytest
from helpers import ROOT

SCRIPT = ROOT / "scripts" / "results_tables.py"
SUMMARY = ROOT / "docs" / "results" / "summary.json"
# the tables each document must carry (the begin markers' flags); any agent table must be marked
REQUIRED = {
    "README.md": {""},  # its other marked tables (now --counter) are checked too
    "docs/results.md": {"", "--paired", "--against open_loop", "--counter", "--tail", "--iqm"},
}


def _script():
    spec = importlib.util.spec_from_file_location("results_tables", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("document", sorted(REQUIRED))
def test_published_tables_are_the_scripts_tables_of_the_summary(document):
    script = _script()
    rows = json.loads(SUMMARY.read_text())
    text = (ROOT / document).read_text()
    blocks = script.blocks(text)
    assert REQUIRED[document] <= {flags for flags, _ in blocks}
    for flags, body in blocks:
        expected = script.table(rows, **script.table_options(flags))
        assert body == expected, (
            f"{document}: the table of `results_tables.py {flags}` is stale (run "
            "scripts/results_tables.py --write)"
        )
    assert script.update(text, rows) == text
    outside = script.BLOCK.sub("", text)
    assert not re.search(r"^\| agent +\|", outside, flags=re.M), (
        f"{document}: an agent table outside the results_tables.py markers (put them around it, "
        "then run scripts/results_tables.py --write)"
    )


def test_write_rewrites_the_marked_tables_only():
    script = _script()
    rows = [
        {
            "env": "bot_env/Scenario1-v0",
            "agent": "oracle",
            "cost": 70.0,
            "counter_detection_pct": 2,
        },
        {"env": "bot_env/Scenario1-v0", "agent": "mdp", "regret": 1.5, "regret_ci": 0.2},
    ]
    rows[1]["counter_detection_pct"] = 16.4
    stale = "| agent | Scenario 1 |\n|---|---|\n| mdp | +9.999 |"
    text = (
        "Intro, kept.\n\n<!-- begin results_tables.py -->\n\n"
        f"{stale}\n\n<!-- end results_tables.py -->\n\nBetween, kept.\n"
        "<!-- begin results_tables.py --counter -->\n<!-- end results_tables.py -->\nEnd.\n"
    )
    new = script.update(text, rows)
    assert new != text and script.update(new, rows) == new  # a second write changes nothing
    assert new.startswith("Intro, kept.\n\n") and "\n\nBetween, kept.\n" in new
    assert new.endswith("<!-- end results_tables.py -->\nEnd.\n")
    assert script.blocks(new) == [
        ("", script.table(rows)),
        ("--counter", script.table(rows, counter=True)),
    ]
    assert "+1.500 ± 0.200" in new and "16%" in new and "+9.999" not in new


def test_check_passes_on_the_published_documents():
    out = subprocess.run(
        [sys.executable, str(SCRIPT), "--check"], capture_output=True, text=True, check=False
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert out.stdout.count("up to date") == len(REQUIRED)
