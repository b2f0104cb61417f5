"""The documentation site (mkdocs.yml): its link hook, its strictness, its API coverage, its code.

``make docs`` (run by CI after the suite) builds the real site with ``--strict``; these tests
check what that build relies on: that a strict build with the site's link policy fails on a
broken link or anchor and passes on a link to a repository file outside ``docs/``, that the API
pages cover every module of both packages, and that the getting-started page's Python runs.
"""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from helpers import ROOT

HOOK = ROOT / "docs" / "_hooks" / "repo_links.py"
PACKAGES = ("bot_env", "agents")


def _hook():
    spec = importlib.util.spec_from_file_location("repo_links", HOOK)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _rewrite(markdown: str, page: str = "rl.md", repo_url: str | None = None) -> str:
    text, missing = _hook().rewrite_links(markdown, page, ROOT / "docs", ROOT, repo_url)
    assert not missing, missing
    return text


def test_links_outside_docs_become_repository_paths():
    md = "See [the experiment](../configs/experiments/paper.yaml#L5) and [rl](rl.md#tuning)."
    assert _rewrite(md) == (
        "See the experiment (`configs/experiments/paper.yaml`) and [rl](rl.md#tuning)."
    )
    # the path as the link's text is not repeated; a page in a subfolder climbs one more level
    md = "[`scripts/tune_rl.py`](../../scripts/tune_rl.py)"
    assert _rewrite(md, page="tuning/README.md") == "`scripts/tune_rl.py`"
    # with a repository address, a link to the file on the host
    out = _rewrite("[the Makefile](../Makefile)", repo_url="https://example.org/o/r/")
    assert out == "[the Makefile](https://example.org/o/r/blob/main/Makefile)"


def test_links_in_code_and_urls_are_left_alone():
    md = (
        "`[x](../Makefile)` and [web](https://example.org/a.md) and [up](#top)\n"
        "```\n[x](../Makefile)\n```\n"
    )
    assert _rewrite(md) == md


def test_a_missing_repository_file_is_reported():
    _, missing = _hook().rewrite_links("[x](../no/such.yaml)", "a.md", ROOT / "docs", ROOT)
    assert missing == ["no/such.yaml"]


def test_sphinx_roles_in_docstrings_become_code():
    spec = importlib.util.spec_from_file_location("griffe_roles", HOOK.with_name("griffe_roles.py"))
    assert spec is not None and spec.loader is not None
    roles = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(roles)
    text = (
        "See :class:`~bot_env.mission.Mission`, :func:`batched_info`, :py:meth:`.act` and "
        ":data:`the ids <bot_env.registration.SCENARIO_IDS>`; ``x`` stays."
    )
    assert roles.strip_roles(text) == (
        "See `Mission`, `batched_info`, `act` and `the ids`; ``x`` stays."
    )


def _site(tmp_path: Path, page: str) -> subprocess.CompletedProcess[str]:
    """A strict build of a one-page site with the real site's hook and link validation."""
    real = yaml.safe_load(
        "\n".join(
            line
            for line in (ROOT / "mkdocs.yml").read_text().splitlines()
            if "!!python" not in line  # the slugify tag: yaml.safe_load cannot build it
        )
    )
    (tmp_path / "docs").mkdir(exist_ok=True)
    (tmp_path / "configs").mkdir(exist_ok=True)
    (tmp_path / "configs" / "x.yaml").write_text("a: 1\n")
    (tmp_path / "docs" / "index.md").write_text(page)
    (tmp_path / "docs" / "other.md").write_text("# Other\n\n## A section\n")
    config = {
        "site_name": "t",
        "theme": {"name": "mkdocs"},
        "nav": ["index.md", "other.md"],
        "validation": real["validation"],
        "hooks": [str(HOOK)],
        "markdown_extensions": ["toc"],
    }
    (tmp_path / "mkdocs.yml").write_text(yaml.safe_dump(config))
    return subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(tmp_path / "s")],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_strict_build_passes_with_links_to_repository_files(tmp_path):
    out = _site(tmp_path, "# Home\n\n[x](../configs/x.yaml), [o](other.md#a-section)\n")
    assert out.returncode == 0, out.stderr
    html = (tmp_path / "s" / "index.html").read_text()
    assert "<code>configs/x.yaml</code>" in html


@pytest.mark.parametrize(
    "link",
    ["[gone](gone.md)", "[o](other.md#no-such-section)", "[y](../configs/y.yaml)"],
)
def test_strict_build_fails_on_a_broken_link(tmp_path, link):
    out = _site(tmp_path, f"# Home\n\n{link}\n")
    assert out.returncode != 0
    assert "WARNING" in out.stderr, out.stderr


def _modules() -> set[str]:
    out = set()
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            parts = path.relative_to(ROOT).with_suffix("").parts
            out.add(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return out


def test_api_reference_covers_every_module():
    """Every module has a ``::: module`` directive, or one of its package's with submodules."""
    direct, with_submodules = set(), set()
    for page in sorted((ROOT / "docs" / "api").glob("*.md")):
        text = page.read_text()
        for match in re.finditer(r"^::: (\S+)\n((?:    .*\n)*)", text, flags=re.M):
            (with_submodules if "show_submodules: true" in match.group(2) else direct).add(
                match.group(1)
            )
    modules = _modules()
    assert direct | with_submodules <= modules, (direct | with_submodules) - modules

    def covered(name: str) -> bool:
        parts = name.split(".")
        prefixes = {".".join(parts[:i]) for i in range(1, len(parts))}
        return name in direct | with_submodules or bool(prefixes & with_submodules)

    assert sorted(m for m in modules if not covered(m)) == []


def test_api_pages_are_in_the_nav():
    nav = (ROOT / "mkdocs.yml").read_text()
    for page in sorted((ROOT / "docs" / "api").glob("*.md")):
        assert f"api/{page.name}" in nav, page.name


@pytest.mark.parametrize(
    ("page", "n_blocks", "printed"),
    [
        ("getting_started.md", 2, ["mean cost", "EpisodeResult("]),
        ("agents.md", 1, ["EpisodeResult("]),
    ],
)
def test_python_snippets_run(tmp_path, page, n_blocks, printed):
    """A page's Python snippets run as written, one after the other, printing what they show."""
    text = (ROOT / "docs" / page).read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) == n_blocks
    script = tmp_path / "snippet.py"
    script.write_text("\n".join(blocks))
    out = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, cwd=tmp_path, timeout=600
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert all(p in out.stdout for p in printed), out.stdout[-2000:]


def test_agents_page_lists_every_agent_name_and_option():
    from agents.registry import AGENTS, agent_names

    text = (ROOT / "docs" / "agents.md").read_text()
    body = text.split("\n## The agents by name\n", 1)[1].split("\n## ", 1)[0]
    rows = [
        [cell.strip() for cell in line.strip().strip("|").split("|")]
        for line in body.splitlines()
        if line.startswith("| `")
    ]
    assert rows[-1][0] == "`ALGO:PATH`"  # the RL models, last
    assert {r[0].strip("`") for r in rows[:-1]} == set(agent_names())
    for row in rows:
        name = row[0].strip("`")
        if name in AGENTS:
            for option in AGENTS[name].options:
                assert f"`{option}`" in row[2], (name, option)


def _environment_table_rows(section: str) -> list[list[str]]:
    """The body rows of the tables of one ``## section`` of docs/environment.md, as cells."""
    text = (ROOT / "docs" / "environment.md").read_text()
    body = text.split(f"\n## {section}\n", 1)[1].split("\n## ", 1)[0]
    return [
        [cell.strip() for cell in line.strip().strip("|").split("|")]
        for line in body.splitlines()
        if line.startswith("| `")
    ]


def test_environment_page_lists_the_info_keys_the_env_returns():
    import gymnasium as gym

    import bot_env  # noqa: F401  (registers the ids)

    rows = _environment_table_rows("Info keys")
    documented = {key for row in rows for key in re.findall(r"`(\w+)`", row[0])}
    terms_row = next(row for row in rows if row[0] == "`cost_terms`")
    env = gym.make("bot_env/Scenario4-v0")  # a TMA scenario with the detect-and-hide cost
    _, info = env.reset(seed=0)
    _, _, _, _, stepped = env.step(env.action_space.n // 2)
    assert set(info) == set(stepped) == documented
    for term in stepped["cost_terms"]:
        assert f"`{term}`" in terms_row[3], term


def test_environment_page_scenario_numbers_match_the_scenarios():
    """Targets, actions, observation sizes and steps of each id, from its scenario file."""
    from bot_env.registration import ALL_SCENARIO_IDS
    from bot_env.scenario import load_scenario
    from bot_env.sim.observation import observation_space

    rows = _environment_table_rows("The scenarios in numbers")
    assert [r[0].strip("`") for r in rows] == sorted(ALL_SCENARIO_IDS)
    for row in rows:
        env_id = row[0].strip("`")
        sc = load_scenario(ALL_SCENARIO_IDS[env_id])
        n_actions = sc.carrier.lattice.n_actions
        dims = [observation_space(sc.n_targets, f, n_actions).shape[0] for f in (None, "planner")]
        assert row[1] == str(sc.n_targets), env_id
        assert row[3] == str(n_actions), env_id
        assert row[4] == f"{dims[0]} ({dims[1]})", env_id
        assert row[5] == f"{sc.horizon_steps} ({sc.prefix_steps})", env_id
