"""``python3 -m ota_skill.submissions``: validate a submission folder, report on it as a pull request's check does,
or export a trained run as one."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ota_skill.names import RUN_LAYOUT, RUNS_ROOT
from ota_skill.utils.cli import ERROR_EXIT, prog, run_command


def _limits(args):
    """The Limits the arguments ask for (each left out: `Limits`' default)."""
    from ota_skill.submissions.remote import Limits
    asked = {"step_seconds": args.step_seconds, "episode_seconds": args.episode_seconds, "memory_gb": args.memory_gb}
    return Limits(**{k: v for k, v in asked.items() if v is not None})


def parser() -> argparse.ArgumentParser:
    """The command line: `validate`, `report` and `export` (light: torch and the simulator load after parsing)."""
    p = argparse.ArgumentParser(prog=prog("ota_skill.submissions"),
                                description="Check a community submission, or package a trained run as one "
                                            "(docs/leaderboard.md, 'Submitting a policy').")
    sub = p.add_subparsers(dest="command", required=True, metavar="{validate,report,export}")
    v = sub.add_parser("validate", help="check a submission folder: manifest, weights, and one reset / observe / "
                                        "act on each declared task; exits 1 on any problem",
                       description="Check a submission folder without evaluating it; exits 1 on any problem.")
    v.add_argument("folder", type=Path, help="the submission folder (with submission.json)")
    v.add_argument("--tasks", help="comma-separated tasks to check (default: every task it declares)")
    v.add_argument("--step-seconds", type=float, help="per-call time limit in s (default: Limits.step_seconds, 60)")
    v.add_argument("--episode-seconds", type=float,
                   help="per-episode time limit in s (default: Limits.episode_seconds, 600)")
    v.add_argument("--memory-gb", type=float, help="policy process memory cap in GiB (default: Limits.memory_gb, 8)")
    r = sub.add_parser("report", help="validate, then smoke-evaluate each declared task (1 episode, public seeds) "
                                      "through the isolated process, as Markdown; exits 1 where invalid",
                       description="The pull request's check of a submission folder, as Markdown (nothing is "
                                   "written to results.csv); exits 1 where it is invalid.")
    r.add_argument("folder", type=Path, help="the submission folder (with submission.json)")
    r.add_argument("--tasks", help="comma-separated tasks (default: every task it declares)")
    r.add_argument("--episodes", type=int, default=1, help="smoke episodes per task (default %(default)s)")
    r.add_argument("--out", type=Path, help="write the Markdown here (default: print it)")
    e = sub.add_parser("export", help="package a trained run directory as a non-privileged submission folder",
                       description=f"Package a trained run ({RUNS_ROOT}/{RUN_LAYOUT}) as a submission.")
    e.add_argument("run_dir", type=Path, help="a run directory that ota_skill.train wrote")
    e.add_argument("folder", type=Path, help="the submission folder to create (must not exist)")
    e.add_argument("--name", help="the submission's name (default: the folder's name)")
    e.add_argument("--author", action="append", default=None, help="an author (repeatable)")
    return p


def main(argv: list[str] | None = None) -> int:
    """Run the command line; 0 on success, 1 on an invalid submission, 2 on a usage error."""
    args = parser().parse_args(argv)
    if args.command == "validate":
        from ota_skill.submissions.validate import validate
        try:
            limits = _limits(args)
        except ValueError as err:
            print(f"validate: {err}", file=sys.stderr)
            return ERROR_EXIT
        report = validate(args.folder, args.tasks.split(",") if args.tasks else None, limits)
        print(report.text())
        return 0 if report.ok else 1
    if args.command == "report":
        return _report(args)
    from ota_skill.submissions.errors import SubmissionError
    return run_command("export", SubmissionError, lambda: _export(args))


def _report(args) -> int:
    """Write or print the pull request's report on the folder; 0 where valid, 1 where not."""
    from ota_skill.submissions.report import pr_report
    if args.episodes < 1:
        print("report: --episodes must be >= 1", file=sys.stderr)
        return ERROR_EXIT
    report = pr_report(args.folder, args.tasks.split(",") if args.tasks else None, args.episodes)
    if args.out is None:
        print(report.markdown, end="")
    else:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(report.markdown)
        print(f"{args.folder}: {report.verdict}; wrote {args.out}")
    return 0 if report.ok else 1


def _export(args) -> int:
    """Package the run as the arguments ask; 0 once written."""
    from ota_skill.submissions.export import export
    folder = export(args.run_dir, args.folder, name=args.name, authors=args.author)
    print(f"wrote {folder}; check it with: python3 -m ota_skill.submissions validate {folder}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
