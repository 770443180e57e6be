"""The leaderboard as a static website: `ota-leaderboard --site DIR` (`build.build_site`).

Another rendering of `LEADERBOARD.md`'s tables, not a second implementation of them: the markdown the leaderboard's
modules write is parsed into prose and tables (`markup`), its rows tied to the runs they name (`runs`, `pages`), and
filled into Jinja2 templates (`render`, `templates/`); each run gets a page of its own (`run_page`). No page loads
anything from the network: the stylesheet and script are files beside the pages (`static/`), so the site works from
``file://`` and from any static host; `browser` drives headless Chromium for the screenshot and the tests.
"""
from ota_skill.leaderboard.site.build import build_site

__all__ = ["build_site"]
