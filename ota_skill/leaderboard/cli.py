"""`python -m ota_skill.leaderboard`: regenerate LEADERBOARD.md and figures from the CSVs (--check: compare)."""
import argparse
import sys
from pathlib import Path

from ota_skill.cli import ERROR_EXIT, run_command
from ota_skill.leaderboard.generate import check, render
from ota_skill.leaderboard.schema import RESULTS_SCHEMA, VIEWPOINTS_SCHEMA, LeaderboardError, schema_markdown


def parser() -> argparse.ArgumentParser:
    """The command line: regenerate, `--check` or `--schema`."""
    p = argparse.ArgumentParser(prog="python -m ota_skill.leaderboard", description=main.__doc__)
    p.add_argument("--results", type=Path, default=Path("leaderboard/results.csv"), help="results CSV")
    p.add_argument("--viewpoints", type=Path, default=None, help="viewpoints CSV (default: beside --results)")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: the folder of --results)")
    p.add_argument("--schema", action="store_true", help="print the CSV schemas as markdown and exit")
    p.add_argument("--check", action="store_true",
                   help="write nothing; exit 1 where the committed LEADERBOARD.md or figures differ from the data's")
    return p


def _check(args: argparse.Namespace, out: Path) -> int:
    """Report where the committed files differ from the data's; 1 where any does."""
    problems = check(args.results, out, args.viewpoints)
    for line in problems:
        print(f"leaderboard --check: {line}", file=sys.stderr)
    if problems:
        print(f"leaderboard --check: {len(problems)} difference(s); regenerate with `python -m "
              f"ota_skill.leaderboard` and commit the result", file=sys.stderr)
        return 1
    print(f"{out / 'LEADERBOARD.md'} and its figures are what the data gives")
    return 0


def _render(args: argparse.Namespace, out: Path) -> int:
    """Regenerate the files."""
    print(f"wrote {render(args.results, out, args.viewpoints)}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """`python -m ota_skill.leaderboard`: regenerate LEADERBOARD.md and figures from the CSVs (--check: compare)."""
    args = parser().parse_args(argv)
    if args.schema:
        print(f"## results.csv\n\n{schema_markdown(RESULTS_SCHEMA)}\n\n## viewpoints.csv\n\n"
              f"{schema_markdown(VIEWPOINTS_SCHEMA)}")
        return 0
    if not args.results.exists():
        print(f"leaderboard: {args.results} does not exist; run `python -m ota_skill.bench` first", file=sys.stderr)
        return ERROR_EXIT
    out = args.out or args.results.parent
    return run_command("leaderboard", LeaderboardError,
                       lambda: _check(args, out) if args.check else _render(args, out))
