"""The site's HTML: the Jinja2 templates (`templates/`, package data) filled with a `pages.Page`, and the static
files (`static/`: the stylesheet and the script) copied beside the pages."""
from __future__ import annotations

from functools import cache
from importlib import resources

from jinja2 import Environment, PackageLoader, StrictUndefined, select_autoescape
from markupsafe import Markup

from ota_skill.leaderboard.site.markup import inline
from ota_skill.leaderboard.site.pages import Page
from ota_skill.leaderboard.site.runs import KINDS, Run

STATIC = ("site.css", "site.js")
"""The files of `static/`, copied to the site's `static/`."""


@cache
def environment() -> Environment:
    """The template environment: HTML autoescaped, an unknown name an error, `inline` renders a cell's markdown."""
    env = Environment(loader=PackageLoader("ota_skill.leaderboard.site", "templates"),
                      autoescape=select_autoescape(default=True), undefined=StrictUndefined,
                      trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True)
    env.filters["inline"] = lambda text: Markup(inline(text))
    env.filters["number"] = lambda value: "" if value is None else f"{value:g}"
    env.globals["zip"] = zip
    return env


def render_page(page: Page, pages: list[Page], runs: list[Run]) -> str:
    """The HTML of `page`; `pages` and `runs` fill the navigation."""
    return environment().get_template("page.html").render(
        page=page, pages={p.path: p for p in pages}, runs=runs, kinds=KINDS,
        profiles=[c.profile for c in page.chapters if c.profile])


def static_files() -> list[tuple[str, bytes]]:
    """(name, contents) of each static file."""
    folder = resources.files("ota_skill.leaderboard.site").joinpath("static")
    return [(name, folder.joinpath(name).read_bytes()) for name in STATIC]
