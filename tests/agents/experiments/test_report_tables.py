"""The report's Markdown (tabulate) and HTML (Python-Markdown) and the scripts' tables.

The cells must come out as written (no number reformatted by the table library), the HTML must
say what the Markdown says, and the IQM columns must be in the scenario table and in
``scripts/results_tables.py --iqm``.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from agents.experiments.report import markdown_table, to_html, to_markdown
from agents.experiments.report_sections import scenario_table
from agents.registry import ORACLE_AGENT

ROOT = Path(__file__).resolve().parents[3]


def _cells(markdown: str) -> list[list[str]]:
    """The cells of every table line (header, rows; not the rule) of a Markdown text."""
    lines = [ln for ln in markdown.splitlines() if ln.startswith("|")]
    return [
        [c.strip() for c in ln.strip("|").split("|")]
        for ln in lines
        if not re.fullmatch(r"\|[-:| ]+\|", ln)
    ]


def test_markdown_table_keeps_every_cell_as_written():
    header = ["agent", "n", "regret", "p"]
    rows = [["oracle", "100", "–", "1e-05"], ["**mdp**", "7", "0.020 ± 0.006", "0.10"]]
    text = markdown_table(header, rows)
    assert _cells(text) == [header, *rows]  # "0.020", "0.10", "1e-05" not reformatted
    widths = {len(ln) for ln in text.splitlines()}
    assert len(widths) == 1  # columns aligned: every line as long


def test_html_says_what_the_markdown_says():
    blocks = [
        ("h1", "Title with `code`"),
        ("p", "A **bold** [link](x.html) with no_control, p < 0.05 & more."),
        ("table", ["agent", "cost"], [["no_control", "70.12 ± 0.30"], ["**mdp**", "68.00"]]),
        ("img", "episode_a.png", "A caption with `oracle`."),
        ("pre", "x < y\n"),
    ]
    md = to_markdown(blocks)
    assert "# Title with `code`" in md and "![episode_a](episode_a.png)" in md
    assert _cells(md) == [["agent", "cost"], ["no_control", "70.12 ± 0.30"], ["**mdp**", "68.00"]]
    page = to_html(blocks, "t & u")
    assert "<title>t &amp; u</title>" in page
    assert "<h1>Title with <code>code</code></h1>" in page
    assert "<strong>bold</strong>" in page and '<a href="x.html">link</a>' in page
    assert "no_control, p &lt; 0.05 &amp; more." in page  # no emphasis inside the name
    assert "<th>agent</th>" in page and "<td>no_control</td>" in page
    assert "<td>70.12 ± 0.30</td>" in page and "<td><strong>mdp</strong></td>" in page
    assert '<img alt="episode_a" src="episode_a.png"' in page
    assert "<em>A caption with <code>oracle</code>.</em>" in page
    assert "<pre><code>x &lt; y" in page
    with pytest.raises(ValueError, match="allowed: h1-h3"):
        to_html([("h4", "x")], "t")


def _summary_row(agent: str) -> dict:
    row = {
        "agent": agent,
        "episodes": 100,
        "cost": 70.0,
        "cost_ci": 0.1,
        "cost_iqm": 69.9,
        "cost_iqm_lo": 69.7,
        "cost_iqm_hi": 70.05,
        "detection_pct": 100.0,
        "counter_detection_pct": 0.0,
        "tma_rmse_m": float("nan"),
        "infeasible_pct": 0.0,
    }
    if agent != ORACLE_AGENT:
        row |= {"regret": 1.5, "regret_ci": 0.2}
        row |= {"regret_iqm": 1.2345, "regret_iqm_lo": 1.1, "regret_iqm_hi": 1.4}
    return row


def test_scenario_table_has_the_iqm_columns():
    agents = [ORACLE_AGENT, "mdp"]
    header, rows = scenario_table({a: _summary_row(a) for a in agents}, agents, "mdp")
    cost, regret = header.index("cost IQM [95% CI]"), header.index("regret IQM [95% CI]")
    assert header[cost - 1] == "mean cost (dB)" and header[regret - 1] == "regret vs oracle"
    assert rows[0][cost] == "69.90 [69.70, 70.05]" and rows[0][regret] == "–"
    assert rows[1][regret] == "1.234 [1.100, 1.400]"


def _run_script(tmp_path: Path, *flags: str) -> list[list[str]]:
    rows = [
        {"env": "bot_env/Scenario1-v0", **_summary_row(ORACLE_AGENT)},
        {"env": "bot_env/Scenario1-v0", **_summary_row("mdp")},
        {"env": "bot_env/Scenario3-v0", **_summary_row("mdp")},
    ]
    rows[1] |= {"vs_reference": 0.0, "regret_p95": 2.0, "regret_worst": 3.0}
    rows[1] |= {"vs_open_loop": -0.5, "vs_open_loop_ci": 0.1, "counter_detection_pct": 16.4}
    path = tmp_path / "summary.json"
    path.write_text(json.dumps(rows))
    script = ROOT / "scripts" / "results_tables.py"
    out = subprocess.run(
        [sys.executable, str(script), str(path), *flags],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return _cells(out)


def test_results_tables_prints_the_regret_and_the_iqm_tables(tmp_path):
    mdp = "**quantized MDP planner, default (`mdp`: open-loop feedback)**"
    assert _run_script(tmp_path) == [
        ["agent", "Scenario 1", "Scenario 3"],
        ["oracle (privileged bound)", "70.00 dB", "–"],
        [mdp, "+1.500 ± 0.200", "+1.500 ± 0.200"],
    ]
    assert _run_script(tmp_path, "--iqm")[1:] == [
        ["oracle (privileged bound)", "69.90 [69.70, 70.05] dB", "–"],
        [mdp, "1.234 [1.100, 1.400]", "1.234 [1.100, 1.400]"],
    ]
    assert _run_script(tmp_path, "--tail")[2] == [mdp, "2.00 / 3.00", "–"]
    assert _run_script(tmp_path, "--against", "open_loop")[1:] == [[mdp, "-0.500 ± 0.100", "–"]]
    assert _run_script(tmp_path, "--counter")[1:] == [
        ["oracle (privileged bound)", "0%", "–"],
        [mdp, "16%", "0%"],
    ]


def test_results_tables_names_the_baselines_it_can_pair_against(tmp_path):
    with pytest.raises(subprocess.CalledProcessError) as err:
        _run_script(tmp_path, "--against", "greedy")
    assert "against: got 'greedy'; allowed: one of ['open_loop']" in err.value.stderr


def test_bot_eval_table_cells():
    from agents.experiments.statistics import format_table

    row = {"env": "bot_env/Scenario1-v0", **_summary_row("mdp"), "vs_reference": 0.25}
    row |= {"vs_reference_ci": 0.1, "p_value": 0.0123, "decision_p50_ms": 1.234}
    row |= {"replan_p50_s": float("nan")}
    header, cells = _cells(format_table([row], reference="greedy"))
    assert header == [
        "env",
        "agent",
        "n",
        "mean cost (dB)",
        "regret vs oracle",
        "regret IQM [95% CI]",
        "vs greedy (p)",
        "detect %",
        "counter-det %",
        "TMA RMSE (m)",
        "decision p50 (ms)",
        "replan p50 (s)",
    ]
    assert cells == [
        "bot_env/Scenario1-v0",
        "mdp",
        "100",
        "70.00 ± 0.10",
        "1.50 ± 0.20",
        "1.234 [1.100, 1.400]",
        "0.25 ± 0.10 (0.012)",
        "100",
        "0",
        "–",
        "1.23",
        "–",
    ]
