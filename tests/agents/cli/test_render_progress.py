"""``bot render`` says each of its long stages on stderr, off a terminal too (issue 25)."""

from __future__ import annotations

import re

from agents.cli import main

ENV = "bot_env/Scenario1-v0"


def _stages(capsys) -> list[str]:
    return [line for line in capsys.readouterr().err.splitlines() if line.startswith("bot render")]


def test_bot_render_says_each_stage_and_nothing_with_no_progress(tmp_path, capsys):
    out = tmp_path / "a.gif"
    argv = ["render", "--env", ENV, "--agent", "no_control", "--every", "40", "--seed", "2"]
    assert main([*argv, "--out", str(out)]) == 0
    playing, drawing, writing = _stages(capsys)
    assert re.fullmatch(rf"bot render: playing no_control on {ENV}, seed 2 \(\d+ steps\)", playing)
    match = re.fullmatch(r"bot render: drawing (\d+) frames \(every 40 of (\d+) times\)", drawing)
    assert match is not None, drawing
    n_frames, n_times = int(match[1]), int(match[2])
    assert n_frames == len(range(0, n_times, 40)) + ((n_times - 1) % 40 != 0)
    assert writing == f"bot render: writing {out} ({n_frames} frames, 64 colours)"
    assert out.is_file()
    assert main([*argv, "--out", str(tmp_path / "b.gif"), "--no-progress"]) == 0
    assert _stages(capsys) == []
    assert (tmp_path / "b.gif").read_bytes() == out.read_bytes()  # progress changes nothing
    saved = tmp_path / "ep.npz"
    assert main([*argv, "--out", str(out), "--save-record", str(saved), "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["render", "--record", str(saved), "--every", "40", "--out", str(out)]) == 0
    (drawn, written) = _stages(capsys)  # a saved record: no episode to play
    assert drawn == drawing and written == writing
