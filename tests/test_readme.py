"""The README is a front page whose commands exist, the documentation's namelist reference is
the code's own key metadata, and CI runs the README's test and docs commands."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
DOCS_COMMAND = "python -m sphinx -W --keep-going -b html docs docs/_build/html"


def _run(*args: str) -> str:
    return subprocess.run([sys.executable, *args], cwd=ROOT, check=True, capture_output=True,
                          text=True).stdout


def test_docs_namelist_reference_is_the_keys_output() -> None:
    """The page the docs build generates (docs/_ext/generate.py, which docs/conf.py runs) holds
    every group and every key row of ``python -m pysph_iad keys``, unchanged, under headings
    that start at ## (the including page has the # title), and the page includes it."""
    keys = _run("-m", "pysph_iad", "keys")
    page = _run(str(ROOT / "docs" / "_ext" / "generate.py"), "namelist")
    rows = [ln for ln in keys.splitlines() if ln.startswith("| `")]
    groups = re.findall(r"^#+ (`&\w+`.*)$", keys, re.M)
    assert len(rows) > 100 and len(groups) >= 10
    page_lines = set(page.splitlines())
    assert all(row in page_lines for row in rows)
    assert all(f"## {g}" in page_lines for g in groups)
    assert min(len(m) for m in re.findall(r"^(#+) ", page, re.M)) == 2
    include = (ROOT / "docs" / "guide" / "namelist.md").read_text()
    assert "```{include} ../_generated/namelist_keys.md" in include
    # the README keeps no copy of the table to fall behind
    assert "<!-- keys:begin" not in README and "| `scheme` |" not in README


def test_readme_is_a_front_page_whose_commands_exist() -> None:
    """At most 250 lines; every bootstrap action it names is one the script has, every
    ``python -m pysph_iad`` word it names is a subcommand or a shipped scene, every relative
    link and picture it shows exists."""
    assert README.count("\n") <= 250
    assert "bash scripts/bootstrap.sh test" in README
    bootstrap = (ROOT / "scripts" / "bootstrap.sh").read_text()
    actions = set(re.findall(r"^  (\w+)\)", bootstrap, re.M))
    for action in re.findall(r"bash scripts/bootstrap\.sh (\w+)", README):
        assert action in actions, action
    usage = _run("-m", "pysph_iad", "--help")
    subcommands = set(re.findall(r"^python -m pysph_iad ([\w-]+)", usage, re.M))
    scenes = {ln.split()[0] for ln in _run("-m", "pysph_iad", "list").splitlines() if ln.strip()}
    for word in re.findall(r"python -m pysph_iad ([\w./-]+)", README):
        assert word in subcommands or word in scenes or (ROOT / word).is_file(), word
    for target in re.findall(r"\]\(([^)#\s]+)", README):
        if "://" not in target:
            assert (ROOT / target).exists(), target


def test_ci_runs_the_readme_test_and_docs_commands() -> None:
    """.ci/run runs the README's test command and then the docs build, and the bootstrap
    script's docs action is the docs command the README gives."""
    ci = (ROOT / ".ci" / "run").read_text()
    assert "bash scripts/bootstrap.sh test" in ci
    assert "bash scripts/bootstrap.sh docs" in ci
    assert ci.index("bootstrap.sh test") < ci.index("bootstrap.sh docs")
    assert DOCS_COMMAND in README
    bootstrap = (ROOT / "scripts" / "bootstrap.sh").read_text()
    docs_action = re.search(r"^  docs\) (.*)$", bootstrap, re.M).group(1)
    assert DOCS_COMMAND.removeprefix("python ") in docs_action
    extras = (ROOT / "pyproject.toml").read_text().split("[project.optional-dependencies]")[1]
    assert re.search(r"^docs = \[.*\bsphinx\b", extras, re.M)
