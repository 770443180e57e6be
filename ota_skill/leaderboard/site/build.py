"""`build_site`: the leaderboard as a static site, from what `LEADERBOARD.md` is generated from (results.csv, the
episode records, viewpoints.csv, the submissions' manifests, the figures), deterministically.

Pages (every one at the root, so each link is a file name): `index.html` (each profile's tables as
`sections.profile_section` writes them, the filters, the submissions), `method-<name>.html` and
`submission-<name>.html` (`run_page`), `compute.html` (`compute.compute_section`), `about.html` (the legend, the
schemas, the downloads). Beside them: `figures/` (the committed figures, which `ota-leaderboard --check` keeps
current), `results.csv`, `viewpoints.csv`, `episodes/`, `data.json`, `videos/` (where episodes were recorded), and
`static/`. The site is written to a temp folder beside the output and swapped in whole.
"""
from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from pathlib import Path

import pandas as pd

from ota_skill.evaluation.episodes import FOLDER as EPISODES
from ota_skill.leaderboard.blocks import HIDDEN_SUFFIX
from ota_skill.leaderboard.compute import compute_points, compute_section
from ota_skill.leaderboard.generate import grid_results
from ota_skill.leaderboard.legend import LEGEND
from ota_skill.leaderboard.schema import PROFILES, RESULTS_SCHEMA, VIEWPOINTS_SCHEMA, LeaderboardError, schema_markdown
from ota_skill.leaderboard.sections import profile_section
from ota_skill.leaderboard.site.markup import Table, pieces
from ota_skill.leaderboard.site.pages import Page, Video, chapter, page
from ota_skill.leaderboard.site.render import render_page, static_files
from ota_skill.leaderboard.site.run_page import manifest_part, profile_part
from ota_skill.leaderboard.site.runs import Run, by_label, site_runs
from ota_skill.leaderboard.store import read_records, read_results, read_viewpoints
from ota_skill.leaderboard.submission_info import SUBMISSIONS_DIR, submissions_section
from ota_skill.leaderboard.tables import TABLE_II
from ota_skill.names import TASK_TITLES, TASKS
from ota_skill.submissions.manifest import MANIFEST
from ota_skill.utils.files import atomic_write_text

MARKER = ".ota-leaderboard-site"
"""The file that marks a folder as one `build_site` wrote: the only kind of non-empty folder it replaces."""
FIGURES = "figures"
"""The figures' folder beside `results.csv`, copied as it is."""
VIDEOS = "runs/videos"
"""Where `ota-bench --video` writes episodes (`<profile>/<task>/<name>/seed<k>/*.mp4`), relative to the folder above
the results file's; copied where there are any."""
SR_HEADING, EL_HEADING = "### Table I: success rate", f"### {TABLE_II}"
"""How the parts of `sections.profile_section` that hold Tables I and II start."""


def profile_figures(figures: Path, profile: str) -> list[str]:
    """The committed figures of one profile, in `generate.render`'s order, as links from the site's root."""
    names = [f"result_proportion_{profile}.png", f"looking_{profile}.png",
             *(f"viewpoints_{profile}_{t}.png" for t in TASKS)]
    return [f"{FIGURES}/{n}" for n in names if (figures / n).is_file()]


def _tables(parts: list[str], heading: str) -> list[Table]:
    """The tables of the part of a profile's markdown that starts with `heading`."""
    part = next((p for p in parts if p.startswith(heading)), "")
    return [p.table for p in pieces(part) if p.table is not None]


def _videos(videos: Path | None, run: Run, profile: str) -> list[tuple[Path, Video]]:
    """(file, its video on the site) of each recorded episode of the run in `profile`, in task and seed order."""
    if videos is None:
        return []
    out = []
    for task in TASKS:
        for mp4 in sorted((videos / profile / task / run.name).glob("seed*/*.mp4")):
            src = f"videos/{mp4.relative_to(videos).as_posix()}"
            out.append((mp4, Video(src, f"{TASK_TITLES[task]}, {mp4.parent.name}, {mp4.stem}")))
    return out


def _json_rows(df: pd.DataFrame) -> list[dict]:
    """The results rows as JSON objects, an empty cell as null."""
    return [{k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()}
            for row in df.to_dict(orient="records")]


def data_json(df: pd.DataFrame, runs: list[Run], submissions: Path | None) -> str:
    """`data.json`: every results row, every run with its page, every manifest."""
    manifests = {r.name: json.loads((submissions / r.name / MANIFEST).read_text()) for r in runs
                 if r.submission and submissions is not None and (submissions / r.name / MANIFEST).is_file()}
    data = {"results": _json_rows(df), "manifests": manifests,
            "runs": [{"name": r.name, "submission": r.submission, "observes": r.kind, "page": r.page} for r in runs]}
    return json.dumps(data, indent=1, sort_keys=True, ensure_ascii=False) + "\n"


def _downloads(root: Path) -> str:
    """The markdown of the downloads: what the site carries of the data."""
    viewpoints = "- [viewpoints.csv](viewpoints.csv): the viewpoints chosen at each step\n" \
        if (root / "viewpoints.csv").is_file() else ""
    return ("## Downloads\n\n- [results.csv](results.csv): one row per run and update count (schema below)\n"
            f"{viewpoints}- [data.json](data.json): every row, every run and its page, every manifest\n"
            f"- `{EPISODES}/<profile>/<run id>.jsonl`: each run's episode records, linked from its page")


class _Site:
    """The data of one build, read once."""

    def __init__(self, results_csv: Path, viewpoints_csv: Path | None, videos: Path | None):
        self.results_csv, self.root = results_csv, results_csv.parent
        self.df = read_results(results_csv)
        self.records = read_records(self.df, results_csv)
        vp_path = viewpoints_csv or self.root / "viewpoints.csv"
        self.viewpoints = read_viewpoints(vp_path) if vp_path.is_file() else None
        self.submissions = self.root / SUBMISSIONS_DIR if (self.root / SUBMISSIONS_DIR).is_dir() else None
        self.runs = site_runs(self.df, self.submissions)
        self.labels = by_label(self.runs)
        default_videos = self.root.resolve().parent / VIDEOS
        self.videos = videos if videos is not None else default_videos if default_videos.is_dir() else None
        self.profiles = [p for p in reversed(PROFILES) if (self.df.profile == p).any()]
        self.parts: dict[str, list[str]] = {}

    def index(self) -> Page:
        """Each profile's tables, then the submissions."""
        grids = grid_results(self.results_csv, None)
        chapters = []
        for profile in self.profiles:
            rows = self.df[self.df.profile == profile]
            self.parts[profile] = profile_section(rows, profile, profile_figures(self.root / FIGURES, profile),
                                                  self.records, self.submissions, grids)
            chapters.append(chapter("\n\n".join(self.parts[profile]), self.labels, profile))
        if (subs := submissions_section(self.df, self.results_csv)) is not None:
            chapters.append(chapter(subs, self.labels))
        return page("index.html", "Leaderboard", chapters, board=True)

    def run_page(self, run: Run) -> tuple[Page, list[tuple[Path, Video]]]:
        """A run's page (after `index`, whose tables it quotes) and the videos it shows."""
        chapters, videos = [], []
        if run.submission:
            chapters.append(chapter(manifest_part(run, self.df, self.submissions), self.labels))
        rows = run.rows(self.df)
        for profile in [p for p in self.profiles if (rows.profile == p).any()]:
            own = rows[rows.profile == profile]
            tables = {"sr": _tables(self.parts[profile], SR_HEADING), "el": _tables(self.parts[profile], EL_HEADING)}
            figures = self._viewpoint_figures(run, profile)
            found = _videos(self.videos, run, profile)
            videos += found
            chapters.append(chapter(profile_part(run, own, tables, figures, self.records, self.submissions,
                                                 self.results_csv), self.labels, profile, tuple(v for _, v in found)))
        return page(run.page, run.label, chapters), videos

    def _viewpoint_figures(self, run: Run, profile: str) -> list[str]:
        """The viewpoint figures of the tasks where the run chose viewpoints in `profile`."""
        if self.viewpoints is None:
            return []
        vp, names = self.viewpoints, [run.name, run.name + HIDDEN_SUFFIX]
        mine = vp[(vp.profile == profile) & vp.method.isin(names) & (vp.submission == run.submission)]
        return [f for f in profile_figures(self.root / FIGURES, profile)
                if any(f.endswith(f"_{profile}_{t}.png") for t in set(mine.task))]

    def compute(self) -> Page:
        """SR against updates, its figure and table."""
        figure = f"{FIGURES}/compute.png" if (self.root / FIGURES / "compute.png").is_file() else None
        points = compute_points(self.df, self.records)
        text = compute_section(points, figure) if not points.empty else "## How each method grows with compute\n\n" \
            "No run of the project's methods has rows yet."
        return page("compute.html", "Compute", [chapter(text, self.labels)])

    def about(self) -> Page:
        """The legend, the downloads, the schemas."""
        schemas = (f"## results.csv\n\n{schema_markdown(RESULTS_SCHEMA)}\n\n"
                   f"## viewpoints.csv\n\n{schema_markdown(VIEWPOINTS_SCHEMA)}")
        text = f"## How to read the tables\n\n{LEGEND}\n\n{_downloads(self.root)}\n\n{schemas}"
        return page("about.html", "About the numbers", [chapter(text, self.labels)])


def _copy_data(site: _Site, out: Path) -> None:
    """The data the pages link to: results, viewpoints, records, figures."""
    shutil.copy2(site.results_csv, out / "results.csv")
    if (site.root / "viewpoints.csv").is_file():
        shutil.copy2(site.root / "viewpoints.csv", out / "viewpoints.csv")
    for folder in (EPISODES, FIGURES):
        if (site.root / folder).is_dir():
            shutil.copytree(site.root / folder, out / folder)


def _replace(built: Path, out: Path) -> None:
    """Swap the built folder in for `out`: refused where `out` holds files and no `MARKER` (not a site)."""
    if out.exists() and any(out.iterdir()) and not (out / MARKER).is_file():
        raise LeaderboardError(f"{out} holds files and is not a site `ota-leaderboard --site` built; name an empty "
                               "or new folder")
    old = out.with_name(f".{out.name}.old")
    shutil.rmtree(old, ignore_errors=True)
    if out.exists():
        os.replace(out, old)
    os.replace(built, out)
    shutil.rmtree(old, ignore_errors=True)


def build_site(results_csv: str | Path, out_dir: str | Path, viewpoints_csv: str | Path | None = None,
               videos: str | Path | None = None) -> list[str]:
    """Write the site under `out_dir` from the data beside `results_csv`; returns its pages (paths from the root).

    `viewpoints_csv` defaults to `viewpoints.csv` beside `results_csv`; `videos` to `VIDEOS` where it exists.
    """
    results_csv, out = Path(results_csv), Path(out_dir)
    site = _Site(results_csv, Path(viewpoints_csv) if viewpoints_csv else None, Path(videos) if videos else None)
    pages = [site.index()]
    videos_found = []
    for run in site.runs:
        run_page, found = site.run_page(run)
        pages.append(run_page)
        videos_found += found
    pages += [site.compute(), site.about()]
    out.parent.mkdir(parents=True, exist_ok=True)
    built = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.build-"))
    try:
        for p in pages:
            atomic_write_text(built / p.path, render_page(p, pages, site.runs))
        for name, data in static_files():
            (built / "static").mkdir(exist_ok=True)
            (built / "static" / name).write_bytes(data)
        _copy_data(site, built)
        for src, video in videos_found:
            (built / video.src).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, built / video.src)
        atomic_write_text(built / "data.json", data_json(site.df, site.runs, site.submissions))
        atomic_write_text(built / MARKER, "written by ota-leaderboard --site; rebuilt whole on each run\n")
        os.chmod(built, 0o755)
        _replace(built, out)
    finally:
        shutil.rmtree(built, ignore_errors=True)
    return [p.path for p in pages]
