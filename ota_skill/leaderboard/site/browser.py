"""Headless Chromium for the site: the system's browser (Debian's `chromium`, or `OTA_CHROMIUM`) driven by Playwright,
which downloads no browser of its own here; the index's screenshot (`index_screenshot`) and the browser tests use it."""
from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
"""Where Debian's `chromium` package puts the browser (`scripts/setup.sh` installs it)."""
SCREEN = (1280, 860)
"""The screenshot's viewport in CSS pixels (width, height)."""


class BrowserError(RuntimeError):
    """No browser to drive: Chromium or Playwright is not installed."""


def chromium_path() -> str | None:
    """The browser to drive: `OTA_CHROMIUM` where set, else `CHROMIUM` (or `chromium` on PATH) where installed."""
    named = os.environ.get("OTA_CHROMIUM") or CHROMIUM
    return named if Path(named).is_file() else shutil.which("chromium")


@contextmanager
def chromium(dark: bool = False) -> Iterator[object]:
    """A headless Chromium browser context (Playwright's `BrowserContext`), light or dark, no service workers."""
    path = chromium_path()
    if path is None:
        raise BrowserError(f"no Chromium at {CHROMIUM} (apt-get install chromium, or set OTA_CHROMIUM)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        raise BrowserError("playwright is not installed (pip install -e '.[test]')") from None
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=path, headless=True, args=["--disable-gpu"])
        try:
            yield browser.new_context(viewport={"width": SCREEN[0], "height": SCREEN[1]},
                                      color_scheme="dark" if dark else "light", service_workers="block")
        finally:
            browser.close()


def screenshot(url: str, png: str | Path, dark: bool = False) -> Path:
    """A screenshot of the top of the page at `url` (its first `SCREEN`), written to `png`."""
    png = Path(png)
    png.parent.mkdir(parents=True, exist_ok=True)
    with chromium(dark) as context:
        page = context.new_page()
        page.goto(url, wait_until="load")
        page.screenshot(path=str(png))
    return png


def index_screenshot(results_csv: str | Path, png: str | Path, viewpoints_csv: str | Path | None = None) -> Path:
    """Build the site from `results_csv` in a temporary folder and write a screenshot of its index to `png`."""
    from ota_skill.leaderboard.site.build import build_site
    with tempfile.TemporaryDirectory() as tmp:
        site = Path(tmp) / "site"
        build_site(results_csv, site, viewpoints_csv)
        return screenshot((site / "index.html").resolve().as_uri(), png)
