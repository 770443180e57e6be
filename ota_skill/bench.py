"""``python -m ota_skill.bench --all``: train (or reuse) and evaluate the compared methods, write the leaderboard.

The command line of the benchmark grid (`ota_skill.benchmark.grid`, whose docstring says what a run id covers and
when a run is redone). ``--all`` runs the paper's eight compared methods (`ota_skill.names.METHODS`) on its eight
tasks; ``--methods`` may also name the ablations and demo variants (`names.KNOWN_METHODS`). ``--video`` also films
every episode it evaluates into ``<--runs>/videos/<profile>/<task>/<method>/seed<k>/``.

``--submission leaderboard/submissions/<name>`` evaluates a community policy under the same
protocol and seeds (no training) and adds its rows marked as a submission: validated first, its
policy in a separate process under time limits, a progress bar per task, ``--resume`` continuing an
interrupted evaluation from its per-episode records, hidden seeds with ``OTA_HIDDEN_SEED_SALT``
(`ota_skill.submissions.evaluation`). A submission that fails writes nothing.

``--executor ray`` runs each (method, task, seed) as a Ray task (``--ray-address`` joins an
existing cluster); rows come back to the same CSV. ``local`` runs them one after another.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from ota_skill.names import METHODS, RUN_LAYOUT, RUNS_ROOT, TASKS
from ota_skill.training.profiles import PROFILES
from ota_skill.utils.cli import prog


def parser() -> argparse.ArgumentParser:
    """The command line (light: the simulator, torch and Ray load after parsing)."""
    p = argparse.ArgumentParser(prog=prog("ota_skill.bench"), description=__doc__.splitlines()[0])
    p.add_argument("--all", action="store_true",
                   help=f"the {len(METHODS)} compared methods (ota_skill.names.METHODS) on every task")
    p.add_argument("--tasks", help=f"comma-separated task names (default: all {len(TASKS)}; --all overrides)")
    p.add_argument("--methods", help="comma-separated method names: baselines/<name>.json, ablations included "
                                     "(default: the compared methods; --all overrides)")
    p.add_argument("--seeds", type=int, help="training seeds per (method, task) (default: the profile's, "
                   f"{ {p: q.seeds for p, q in PROFILES.items()} })")
    p.add_argument("--profile", choices=PROFILES, default="quick",
                   help="training scale: smoke (tests), quick (the CPU leaderboard), standard (quick's settings "
                        "for 4x the updates), paper (the released settings, for GPUs); default %(default)s")
    p.add_argument("--episodes", type=int, help="evaluation episodes per seed (default: the profile's, "
                   f"{ {p: q.episodes for p, q in PROFILES.items()} })")
    p.add_argument("--executor", choices=("local", "ray"), default="local",
                   help="local: one run after another in this process; ray: one Ray task per (method, task, seed), "
                        "needs the [ray] extra (default %(default)s)")
    p.add_argument("--ray-address", help="with --executor ray: address of an existing Ray cluster, e.g. auto "
                                         "(default: start a local instance)")
    p.add_argument("--wandb", action="store_true", help="log training runs to wandb (offline unless logged in)")
    p.add_argument("--submission", help="evaluate a community submission folder instead of training")
    p.add_argument("--resume", action="store_true",
                   help="with --submission: continue an interrupted evaluation from its per-episode records")
    p.add_argument("--results", default="leaderboard/results.csv",
                   help="the results CSV to add rows to; LEADERBOARD.md, figures/ and episodes/ are written beside "
                        "it (default %(default)s)")
    p.add_argument("--runs", default=str(RUNS_ROOT),
                   help=f"root of the training run directories, <runs>/{RUN_LAYOUT} (default %(default)s)")
    p.add_argument("--video", action="store_true",
                   help="also film every episode evaluated, into <runs>/videos/<profile>/<task>/<method>/seed<k>/")
    return p


def main(argv=None) -> int:
    p = parser()
    args = p.parse_args(argv)
    if args.resume and not args.submission:
        p.error("--resume goes with --submission (a training grid resumes by itself)")
    if args.episodes is not None and args.episodes < 1:
        p.error("--episodes must be >= 1")
    if args.seeds is not None and args.seeds < 1:
        p.error("--seeds must be >= 1")
    args.episodes = args.episodes or PROFILES[args.profile].episodes
    args.seeds = args.seeds or PROFILES[args.profile].seeds
    if args.wandb:
        os.environ.setdefault("WANDB_MODE", "offline")
    from tqdm import tqdm

    from ota_skill import leaderboard
    from ota_skill.benchmark.grid import (
        device_name,
        estimate_seconds,
        finished_ids,
        missing_demos,
        outdated,
        plan,
        record_demos,
        resumed_share,
        run_all,
        write_rows,
    )
    from ota_skill.submissions import SubmissionError
    from ota_skill.submissions.evaluation import discard_partials, evaluate_submission

    results = Path(args.results)
    if args.submission:
        try:
            rows, views, recorded = evaluate_submission(args.submission, args.profile, args.episodes, args.seeds,
                                                        args.tasks.split(",") if args.tasks else None,
                                                        args.runs if args.video else None, runs_root=args.runs,
                                                        resume=args.resume, device=device_name())
        except SubmissionError as e:
            print(f"bench: {e}", file=sys.stderr)
            return 2
        write_rows(results, rows, views, recorded)
        discard_partials(args.runs, rows)
    else:
        if not (args.all or args.tasks or args.methods):
            p.error("say what to run: --all, --tasks and/or --methods, or --submission")
        try:
            runs = plan(args)
        except ValueError as e:
            p.error(str(e))
        done = finished_ids(results)
        todo = [r for r in runs if not done.issuperset(r.row_ids())]
        missing = missing_demos(todo)
        workers = (os.cpu_count() or 1) if args.executor == "ray" and not args.ray_address else 1
        resuming = sum(resumed_share(r, Path(args.runs)) > 0 for r in todo)
        est = estimate_seconds(todo, Path(args.runs), workers, missing)
        t0 = time.time()
        print(f"plan: {len(runs)} runs ({len(runs) - len(todo)} already finished, {resuming} resume from their "
              f"checkpoints), profile {args.profile}, {runs[0].episodes} episodes per seed, executor {args.executor}"
              f" ({workers} worker{'s' if workers > 1 else ''}); estimated {est / 60:.0f} min"
              f"{' on one worker of the cluster' if args.ray_address else ''}", flush=True)
        for line in outdated(results, todo):
            print(f"redo (its row is of other code or settings): {line}", flush=True)
        if missing:
            print(f"recording demos first: {', '.join(f'{t} ({n} seeds)' for t, n in missing.items())}", flush=True)
            record_demos(missing, args.executor, args.ray_address)
        if args.video and len(todo) < len(runs):
            print(f"--video films the runs evaluated now; film a finished one with `ota-evaluate "
                  f"--run {Path(args.runs) / RUN_LAYOUT} --video <folder>`", flush=True)
        for rows, views, recorded in tqdm(run_all(todo, args), total=len(todo), desc="runs", unit="run"):
            write_rows(results, rows, views, recorded)
        took = time.time() - t0
        print(f"bench: {len(todo)} runs in {took / 60:.1f} min (planned {est / 60:.0f} min, "
              f"{100 * (took - est) / max(est, 1):+.0f}%)")
    md = leaderboard.render(results, results.parent)
    print(md.read_text().split("\n## ", 2)[1] if "\n## " in md.read_text() else md.read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
