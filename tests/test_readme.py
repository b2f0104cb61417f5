"""The README's Python snippet runs as written (as a script, printing what it shows)."""

from __future__ import annotations

import re
import subprocess
import sys

from helpers import ROOT


def test_readme_python_snippet_runs(tmp_path):
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "the README has a Python snippet"
    script = tmp_path / "snippet.py"
    script.write_text(blocks[0])
    out = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, cwd=tmp_path, timeout=600
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert "feasible moves" in out.stdout and "EpisodeResult(" in out.stdout
