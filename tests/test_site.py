"""The leaderboard's static site (`ota-leaderboard --site`), built from the committed data and read in headless
Chromium: it loads cleanly from ``file://`` with no network, sorts and filters with the state in the URL, every link
and image resolves, each run has its page. Without Chromium (or Playwright) the browser tests skip, except where
`OTA_REQUIRE_BROWSER=1` (`.ci/run`): there they fail."""
import json
import os
import time
from pathlib import Path
from urllib.parse import parse_qs, unquote, urlparse

import pytest

from ota_skill.leaderboard.cli import main
from ota_skill.leaderboard.site.browser import SCREEN, BrowserError, chromium
from ota_skill.leaderboard.site.build import build_site
from ota_skill.leaderboard.site.runs import site_runs
from ota_skill.leaderboard.store import read_results
from ota_skill.submissions.manifest import MANIFEST

RESULTS = Path(__file__).resolve().parents[1] / "leaderboard" / "results.csv"
SUBMISSIONS = RESULTS.parent / "submissions"
BUILD_SECONDS = 60
"""The most a build of the committed data may take on 2 cores (issue 38)."""


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The site of the committed data, built once (and timed) by the command pages.yml runs."""
    out = tmp_path_factory.mktemp("site") / "site"
    start = time.perf_counter()
    assert main(["--results", str(RESULTS), "--site", str(out)]) == 0
    seconds = time.perf_counter() - start
    assert seconds < BUILD_SECONDS, f"the site took {seconds:.0f} s to build"
    return out


@pytest.fixture(scope="module")
def browser():
    """A headless Chromium context; skipped where there is none, unless OTA_REQUIRE_BROWSER=1."""
    try:
        with chromium() as context:
            yield context
    except BrowserError as e:
        if os.environ.get("OTA_REQUIRE_BROWSER") == "1":
            pytest.fail(f"OTA_REQUIRE_BROWSER=1 but {e}")
        pytest.skip(str(e))


class Watched:
    """A page with what it logged and requested: console errors, page errors, failed and non-file requests."""

    def __init__(self, context):
        self.page = context.new_page()
        self.problems: list[str] = []
        self.page.on("console", lambda m: m.type == "error" and self.problems.append(f"console: {m.text}"))
        self.page.on("pageerror", lambda e: self.problems.append(f"page error: {e}"))
        self.page.on("requestfailed", lambda r: self.problems.append(f"failed: {r.url} ({r.failure})"))
        self.page.on("request", lambda r: r.url.startswith("file://") or self.problems.append(f"network: {r.url}"))

    def open(self, url: str) -> None:
        """Load `url` and wait until it and what it loads have loaded."""
        self.page.goto(url, wait_until="load")


def _url(site: Path, name: str, query: str = "") -> str:
    return (site / name).resolve().as_uri() + query


def test_every_run_has_a_page_and_data_json_holds_every_row(site):
    df = read_results(RESULTS)
    runs = site_runs(df, SUBMISSIONS)
    assert {p.name for p in site.glob("submission-*.html")} == {f"submission-{p.parent.name}.html"
                                                                 for p in SUBMISSIONS.glob(f"*/{MANIFEST}")}
    assert all((site / r.page).is_file() for r in runs) and any(not r.submission for r in runs)
    data = json.loads((site / "data.json").read_text())
    assert len(data["results"]) == len(df) and {r["page"] for r in data["runs"]} == {r.page for r in runs}
    assert (site / "results.csv").read_bytes() == RESULTS.read_bytes()


def test_the_build_is_deterministic(site, tmp_path):
    again = tmp_path / "again"
    build_site(RESULTS, again)
    ours = sorted(p.relative_to(site) for p in site.rglob("*") if p.is_file())
    assert ours == sorted(p.relative_to(again) for p in again.rglob("*") if p.is_file())
    assert [p for p in ours if (site / p).read_bytes() != (again / p).read_bytes()] == []


def test_index_loads_with_no_error_and_no_network(browser, site):
    watched = Watched(browser)
    watched.open(_url(site, "index.html"))
    assert watched.problems == []
    assert watched.page.locator("table.board").count() > 3
    assert watched.page.locator("form.filters").is_visible()  # the script ran
    assert "Learned methods, ranked" in watched.page.inner_text("main")


def _sortable(page) -> tuple[str, int]:
    """(table id, column) of the SR column with the most distinct values among the index's tables: an 'On Average'
    column of a Table I."""
    found = page.evaluate("""() => Array.from(document.querySelectorAll("table.board")).flatMap(t => {
        const i = Array.from(t.tHead.rows[0].cells).findIndex(c => c.textContent.trim() === "On Average");
        if (i < 0 || !t.closest(".chapter").textContent.includes("Table I: success rate")) return [];
        const values = Array.from(t.tBodies).map(b => b.rows[0].cells[i].dataset.value);
        return [[t.id, i, new Set(values).size]];
    })""")
    table, column, distinct = max(found, key=lambda f: f[2])
    assert distinct > 1, "no Table I column with more than one value to sort"
    return table, column


def _column(page, table: str, column: int) -> list[float]:
    return page.evaluate(f"""() => Array.from(document.getElementById("{table}").tBodies)
        .map(b => parseFloat(b.rows[0].cells[{column}].dataset.value))""")


def test_sorting_by_sr_reorders_rows_by_value_and_keeps_it_in_the_url(browser, site):
    watched = Watched(browser)
    watched.open(_url(site, "index.html"))
    page = watched.page
    table, column = _sortable(page)
    before = _column(page, table, column)
    header = page.locator(f"#{table} th[data-column='{column}'] button")
    header.click()
    descending = _column(page, table, column)
    assert descending == sorted(before, reverse=True)
    header.click()
    assert _column(page, table, column) == sorted(before)
    assert parse_qs(urlparse(page.url).query)["sort"] == [f"{table}.{column}.asc"]
    page.reload(wait_until="load")
    assert _column(page, table, column) == sorted(before)
    assert page.get_attribute(f"#{table} th[data-column='{column}']", "aria-sort") == "ascending"
    assert watched.problems == []


def test_a_filter_hides_the_privileged_block_and_the_url_keeps_it(browser, site):
    watched = Watched(browser)
    watched.open(_url(site, "index.html"))
    page = watched.page
    privileged = page.locator(".part[data-block='privileged']")
    assert privileged.count() > 0 and privileged.first.is_visible()
    page.uncheck("input[name=observes][value=simulator]")
    assert all(not privileged.nth(i).is_visible() for i in range(privileged.count()))
    assert page.locator("tbody[data-kind='active']").first.is_visible()
    assert parse_qs(urlparse(page.url).query)["observes"] == ["active,fixed"]
    page.reload(wait_until="load")
    assert not page.is_checked("input[name=observes][value=simulator]")
    assert all(not privileged.nth(i).is_visible() for i in range(privileged.count()))
    page.check("input[name=submissions]")
    rows = page.locator("tbody[data-kind]")
    shown = [rows.nth(i) for i in range(rows.count()) if rows.nth(i).is_visible()]
    assert shown and all(r.get_attribute("data-submission") is not None for r in shown)
    assert watched.problems == []


def test_every_link_and_image_on_every_page_resolves(browser, site):
    watched = Watched(browser)
    pages = sorted(site.glob("*.html"))
    assert len(pages) > 5
    for path in pages:
        watched.open(path.resolve().as_uri())
        links = watched.page.eval_on_selector_all("a[href]", "els => els.map(e => e.href)")
        for link in links:
            url = urlparse(link)
            assert url.scheme == "file", f"{path.name}: {link} leaves the site"
            target = Path(unquote(url.path))
            assert target.is_file() and site.resolve() in target.resolve().parents, f"{path.name}: {link}"
            if url.fragment and target.suffix == ".html":
                assert f'id="{url.fragment}"' in target.read_text(), f"{path.name}: {link}"
        broken = watched.page.eval_on_selector_all(
            "img", "els => els.filter(e => !e.complete || e.naturalWidth === 0).map(e => e.src)")
        assert broken == [], f"{path.name}: images that do not load"
    assert watched.problems == []


def test_a_submission_page_shows_its_manifest(browser, site):
    watched = Watched(browser)
    for manifest_path in sorted(SUBMISSIONS.glob(f"*/{MANIFEST}")):
        manifest = json.loads(manifest_path.read_text())
        watched.open(_url(site, f"submission-{manifest['name']}.html"))
        text = watched.page.inner_text("main")
        for key in ("authors", "camera_set", "training_budget", "compute", "license", "demos"):
            value = manifest[key]
            assert f"{key}\t{', '.join(value) if isinstance(value, list) else value}" in text, key
        assert "Evaluation seeds:" in text and "public seeds" in text
    assert watched.problems == []


def test_the_theme_button_switches_light_and_dark_and_keeps_the_choice(browser, site):
    watched = Watched(browser)
    watched.open(_url(site, "index.html"))
    page = watched.page
    light = page.evaluate("getComputedStyle(document.body).backgroundColor")
    page.click("button.theme")
    assert page.get_attribute("html", "data-theme") == "dark"
    assert page.evaluate("getComputedStyle(document.body).backgroundColor") != light
    page.reload(wait_until="load")
    assert page.get_attribute("html", "data-theme") == "dark"
    assert watched.problems == []


def test_the_committed_screenshot_is_the_commands_picture():
    png = (Path(__file__).resolve().parents[1] / "docs" / "figures" / "site.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert (int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")) == SCREEN
