"""benchmarks/common.py: the table printer keeps cells as written and aligns them right."""

from __future__ import annotations

import importlib.util

from helpers import ROOT


def _common():
    spec = importlib.util.spec_from_file_location("bench_common", ROOT / "benchmarks" / "common.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_print_table_keeps_the_cells_and_right_aligns_them(capsys):
    _common().print_table(
        "distortion", ["M", "d", "ratio"], [["50", "0.1230", "1e-05"], ["500", "x", "-"]]
    )
    lines = capsys.readouterr().out.splitlines()
    assert lines[:2] == ["", "distortion"]
    table = lines[2:]
    assert [ln.split() for ln in table] == [
        ["M", "d", "ratio"],
        ["---", "------", "-------"],
        ["50", "0.1230", "1e-05"],  # no number reformatted
        ["500", "x", "-"],
    ]
    assert len({len(ln) for ln in table}) == 1  # aligned
    assert not any(ln.endswith(" ") for ln in table)  # the last column right-aligned
