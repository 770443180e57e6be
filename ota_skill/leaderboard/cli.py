"""`python -m ota_skill.leaderboard`: regenerate LEADERBOARD.md and figures from the CSVs (--check: compare; --site:
the static website; --site-screenshot: its index as a PNG)."""
import argparse
import sys
from pathlib import Path

from ota_skill.utils.cli import ERROR_EXIT, prog, run_command

GENERATED_DOCS: tuple[str, ...] = ("README.md", "docs/tasks.md", "docs/methods.md", "docs/results.md")
"""The files holding generated tables (`ota_skill.leaderboard.readme`), relative to the repository root:
``--readme`` with no file rebuilds (or checks) these."""


def parser() -> argparse.ArgumentParser:
    """The command line: regenerate, `--check` or `--schema` (light: pandas loads after parsing)."""
    p = argparse.ArgumentParser(prog=prog("ota_skill.leaderboard"), description=main.__doc__)
    p.add_argument("--results", type=Path, default=Path("leaderboard/results.csv"),
                   help="results CSV (default %(default)s)")
    p.add_argument("--viewpoints", type=Path, default=None, help="viewpoints CSV (default: beside --results)")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: the folder of --results)")
    p.add_argument("--schema", action="store_true", help="print the CSV schemas as markdown and exit")
    p.add_argument("--check", action="store_true",
                   help="write nothing; exit 1 where the committed LEADERBOARD.md or figures differ from the data's "
                        "(with --readme: the generated tables)")
    p.add_argument("--readme", type=Path, nargs="*", default=None, metavar="FILE",
                   help="rebuild the generated tables of the README and docs from their committed files instead, "
                        f"run from the repository root (default: {', '.join(GENERATED_DOCS)}; with --check: compare)")
    p.add_argument("--site", type=Path, metavar="DIR",
                   help="build the leaderboard as a static website in DIR instead (open DIR/index.html; no network)")
    p.add_argument("--site-screenshot", type=Path, metavar="PNG",
                   help="build the site in a temporary folder and write a screenshot of its index to PNG (headless "
                        "Chromium, /usr/bin/chromium or OTA_CHROMIUM; the README's docs/figures/site.png)")
    return p


def _verdict(problems: list[str], ok: str, fix: str) -> int:
    """Print each problem and how to fix them (exit status 1), or `ok` (0)."""
    for line in problems:
        print(f"leaderboard --check: {line}", file=sys.stderr)
    if problems:
        print(f"leaderboard --check: {len(problems)} difference(s); {fix} and commit the result", file=sys.stderr)
        return 1
    print(ok)
    return 0


def _readme(args: argparse.Namespace) -> int:
    """Rebuild the generated tables of the README and docs, or with --check report the ones that differ."""
    from ota_skill.leaderboard.readme import check_readme, write_readme
    root, files = Path.cwd(), args.readme or [Path(f) for f in GENERATED_DOCS]
    if not args.check:
        for path in files:
            print(f"rebuilt {', '.join(write_readme(path, root))} in {path}")
        return 0
    stale = [f"{path}: table {name!r} differs from its file" for path in files for name in check_readme(path, root)]
    return _verdict(stale, f"{', '.join(map(str, files))}: their generated tables are what their files give",
                    "rebuild them with `python -m ota_skill.leaderboard --readme`")


def _check(args: argparse.Namespace, out: Path) -> int:
    """Report where the committed files differ from the data's."""
    from ota_skill.leaderboard.generate import check
    return _verdict(check(args.results, out, args.viewpoints), f"{out / 'LEADERBOARD.md'} and its figures are what "
                    "the data gives", "regenerate with `python -m ota_skill.leaderboard`")


def _render(args: argparse.Namespace, out: Path) -> int:
    """Regenerate the files."""
    from ota_skill.leaderboard.generate import render
    print(f"wrote {render(args.results, out, args.viewpoints)}")
    return 0


def _site(args: argparse.Namespace) -> int:
    """Build the static site, or a screenshot of its index."""
    import time

    from ota_skill.leaderboard.site import build_site
    start = time.perf_counter()
    if args.site_screenshot is None:
        pages = build_site(args.results, args.site, args.viewpoints)
        print(f"wrote {len(pages)} pages to {args.site} in {time.perf_counter() - start:.1f} s; open "
              f"{args.site / 'index.html'}")
        return 0
    from ota_skill.leaderboard.site.browser import index_screenshot
    print(f"wrote {index_screenshot(args.results, args.site_screenshot, args.viewpoints)}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """`python -m ota_skill.leaderboard`: regenerate LEADERBOARD.md and figures from the CSVs (--check: compare)."""
    args = parser().parse_args(argv)
    from ota_skill.leaderboard.schema import RESULTS_SCHEMA, VIEWPOINTS_SCHEMA, LeaderboardError, schema_markdown
    if args.readme is not None:
        return run_command("leaderboard", (LeaderboardError, ValueError, OSError), lambda: _readme(args))
    if args.schema:
        print(f"## results.csv\n\n{schema_markdown(RESULTS_SCHEMA)}\n\n## viewpoints.csv\n\n"
              f"{schema_markdown(VIEWPOINTS_SCHEMA)}")
        return 0
    if not args.results.exists():
        print(f"leaderboard: {args.results} does not exist; run `python -m ota_skill.bench` first", file=sys.stderr)
        return ERROR_EXIT
    if args.site is not None or args.site_screenshot is not None:
        from ota_skill.leaderboard.site.browser import BrowserError
        return run_command("leaderboard", (LeaderboardError, BrowserError, OSError), lambda: _site(args))
    out = args.out or args.results.parent
    return run_command("leaderboard", LeaderboardError,
                       lambda: _check(args, out) if args.check else _render(args, out))
