"""The README is a front page and the docs hold the rest: every relative link resolves (`scripts/check_links.py`, a CI
step), the README stays short and speaks only of the project."""

import re
import runpy
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
LINKS = runpy.run_path(str(REPO / "scripts" / "check_links.py"))
README_MAX_LINES = 160
DEVELOPMENT_WORDS = re.compile(r"\b(session|helper|lent|dirty|history|so far|not yet)\b", re.I)
"""Words of how the project was made rather than of what it is."""
COMMIT = re.compile(r"\b(?=[0-9a-f]*\d)(?=[0-9a-f]*[a-f])[0-9a-f]{7,40}\b")
"""A commit hash: 7-40 hex digits with both a digit and a letter."""


def test_every_relative_link_of_the_markdown_resolves():
    assert LINKS["broken_links"](REPO) == []


def test_the_link_check_catches_a_missing_file_and_a_missing_heading(tmp_path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "page.md").write_text("# A page\n\n## What `it` says: twice\n\n## What `it` says: twice\n")
    (tmp_path / "README.md").write_text(
        "[ok](docs/page.md#what-it-says-twice) [again](docs/page.md#what-it-says-twice-1) [web](https://x.org/y.md)\n"
        "[gone](docs/none.md) ![pic](img.png) <img src=\"docs/\"> [heading](docs/page.md#nothing)\n"
        "`[code](not/a/link.md)`\n```\n[fenced](not/a/link.md)\n```\n")
    found = LINKS["broken_links"](tmp_path, [tmp_path / "README.md"])
    assert found == ["README.md:2: docs/none.md (no such file)", "README.md:2: img.png (no such file)",
                     "README.md:2: docs/page.md#nothing (no heading #nothing in docs/page.md)"]


def test_the_readme_is_a_short_front_page_about_the_project():
    text = (REPO / "README.md").read_text()
    assert len(text.splitlines()) <= README_MAX_LINES
    assert not DEVELOPMENT_WORDS.findall(text) and not COMMIT.findall(text)
    for page in ("getting-started", "tasks", "methods", "evaluation", "leaderboard", "scaling-out", "results",
                 "method"):
        assert f"docs/{page}.md" in text, page


def test_the_docs_index_lists_every_page():
    index = (REPO / "docs" / "README.md").read_text()
    pages = sorted(p.name for p in (REPO / "docs").glob("*.md") if p.name != "README.md")
    assert len(pages) >= 5 and all(f"]({name})" in index for name in pages), pages


@pytest.mark.usefixtures("one_seed_quick")
def test_the_readme_snapshot_orders_the_complete_rows_of_the_profile_with_the_most(tmp_path):
    import pandas as pd

    from ota_skill.leaderboard.readme import snapshot_table
    from ota_skill.names import TASKS

    def rows(method, profile, sr, tasks=TASKS, episodes=10, submission=False, notes="", updates=400):
        return [dict(method=method, task=t, seed=0, profile=profile, episodes=episodes, sr=sr, submission=submission,
                     notes=notes, updates=None if submission else updates) for t in tasks]

    csv = tmp_path / "results.csv"
    pd.DataFrame(rows("ours", "quick", 0.25) + rows("bc_active", "quick", 0.9, TASKS[:7])
                 + rows("oracle", "quick", 0.95, episodes=2) + rows("ours", "smoke", 1.0, episodes=2)
                 + rows("mine", "quick", 0.375, submission=True, notes="privileged: reads the simulator")
                 + rows("c2f_front", "quick", 0.25) + rows("c2f_front", "quick", 0.0, updates=100)
                 + rows("ours", "standard", 0.5, updates=1000)).to_csv(csv, index=False)
    lines = snapshot_table(csv).splitlines()
    assert lines[0] == "| method | SR, mean over the 8 tasks | episodes × seeds per task | updates | profile |"
    # too few tasks or episodes: left out; a method at its most updates; quick has more complete rows than standard
    assert lines[2:] == ["| mine † (privileged) | 0.38 | 10×1 | – | `quick` |",
                         "| C2F (front) | 0.25 | 10×1 | 400 | `quick` |",
                         "| Ours (active) | 0.25 | 10×1 | 400 | `quick` |"]
    # no row at the protocol anywhere: the largest profile's rows with every task, saying what they fall short of
    pd.DataFrame(rows("ours", "quick", 0.25, episodes=5) + rows("bc_active", "quick", 0.9, TASKS[:7])).to_csv(
        csv, index=False)
    assert snapshot_table(csv).splitlines()[2:] == [
        "| Ours (active) | 0.25 | 5×1 (protocol 10×1) | 400 | `quick` |"]
