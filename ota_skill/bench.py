"""``python -m ota_skill.bench --all``: train (or reuse) every method on every task, evaluate, write the leaderboard.

Every (method, task, seed) run is trained with ``ota_skill.training.trainer`` under one profile,
evaluated under the fixed protocol of ``ota_skill.evaluation.evaluator`` and written as one row of
``leaderboard/results.csv``, its chosen viewpoints and its per-episode records
(``leaderboard/episodes/<profile>/<run_id>.jsonl``, `ota_skill.evaluation.episodes`); then the tables and figures
are regenerated. ``--video`` also films every episode it evaluates (`ota_skill.evaluation.videos`) into
``<--runs>/videos/<profile>/<task>/<method>/seed<k>/``. A run whose row already holds the same run id (a hash of method config, task,
seed, profile, episodes, package version, task-code version and training and evaluation code
versions, `ota_skill.versions`) is not repeated, and training resumes from its checkpoint, so an
interrupted bench picks up where it stopped. A row of other code or settings is redone, and the plan
names each; a run directory trained under other code is moved aside and trained afresh, and an
evaluation-code change alone re-evaluates without retraining.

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
import functools
import hashlib
import json
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import torch
from tqdm import tqdm

from ota_skill import __version__, leaderboard, tasks
from ota_skill.evaluation import episodes
from ota_skill.training.profiles import PROFILES, get_profile
from ota_skill.evaluation.evaluator import evaluate
from ota_skill.evaluation.metrics import EpisodeRecord, summarise
from ota_skill.names import KNOWN_METHODS, METHODS, TASKS
from ota_skill.versions import row_version

Recorded = list[tuple[list[EpisodeRecord], str]]
"""Per results row, its episodes' records and the camera set they were evaluated with."""


@functools.cache
def _run_config(task: str, method: str, seed: int, profile: str) -> dict:
    """`train.run_config`, once per process: in the process that trains and evaluates (a Ray worker, too)."""
    from ota_skill.training.config import run_config
    return run_config(task, method, seed, profile)


@dataclass(frozen=True)
class Run:
    """One cell of the grid."""

    method: str
    task: str
    seed: int
    profile: str
    episodes: int

    def run_id(self) -> str:
        """Hash of everything that determines this run's result: the training run's config, episodes, versions."""
        c = self.config
        blob = json.dumps([self.method, c["config"], self.task, self.seed, self.profile, self.episodes, __version__,
                           c["demo_version"], self.code_version()], sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()[:12]

    @property
    def config(self) -> dict:
        """The training run's `config.json` (`train.run_config`; read-only, taken once per process)."""
        return _run_config(self.task, self.method, self.seed, self.profile)

    def code_version(self) -> str:
        """The `code_version` of this run's row: training and evaluation code (`versions.row_version`)."""
        return row_version(self.config["code_version"])

    def run_dir(self, root: Path) -> Path:
        """Where the training run lives."""
        return root / self.profile / self.task / self.method / f"seed{self.seed}"


def device_name() -> str:
    """The device a row is produced on, in words (on a CPU with the torch threads the run used: with
    ``--executor ray`` each run has one, and as many run side by side as there are cores)."""
    if torch.cuda.is_available():
        return f"cuda: {torch.cuda.get_device_name(0)}"
    import os
    threads = torch.get_num_threads()
    return f"cpu: {os.cpu_count()} cores, {threads} torch thread{'s' if threads > 1 else ''}"


def trained(run: Run, run_dir: Path) -> bool:
    """Whether `run_dir` holds a finished training run of exactly this run's config.

    A directory trained under another config, task version or code version (the code changed since)
    is moved aside to `<dir>.stale` (replacing an older one), with a line that says what differs, so
    the run trains afresh.
    """
    from ota_skill.agents.checkpoint import CHECKPOINT, read_checkpoint
    if not (run_dir / CHECKPOINT).exists():
        return False
    saved, current = json.loads((run_dir / "config.json").read_text()), run.config
    if saved != current:
        stale = run_dir.with_name(run_dir.name + ".stale")
        shutil.rmtree(stale, ignore_errors=True)
        run_dir.rename(stale)
        print(f"{run_dir}: trained under another {differences(saved, current)}; moved to {stale.name}, retraining")
        return False
    return bool(read_checkpoint(run_dir)[1].get("finished"))


def differences(saved: dict, current: dict) -> str:
    """What differs between two run configs, in words: version changes as `old -> new`, other keys by name."""
    parts = []
    for key in sorted(set(saved) | set(current)):
        old, new = saved.get(key), current.get(key)
        if old != new:
            versioned = key.endswith("_version") and not isinstance(old, dict)
            parts.append(f"{key} ({old or 'none'} -> {new})" if versioned else key)
    return ", ".join(parts)


def execute(run: Run, runs_root: str, use_wandb: bool = False,
            video: bool = False) -> tuple[list[dict], list[dict], Recorded]:
    """Train (or resume / reuse) and evaluate one run; returns its results and viewpoint rows and its records."""
    from ota_skill.agents.stack import load_policy
    from ota_skill.training.config import resolve
    from ota_skill.training.trainer import train
    run_dir = run.run_dir(Path(runs_root))
    if not trained(run, run_dir):
        train(run.task, run.method, run.seed, run.profile, run_dir, resume=True, use_wandb=use_wandb, progress=False)
    policy = load_policy(run_dir)
    videos = None
    if video:
        from ota_skill.evaluation.videos import video_dir
        videos = video_dir(runs_root, run.profile, run.task, run.method, run.seed)
    records = evaluate(policy, run.task, run.seed, run.episodes, video_dir=videos,
                       num_envs=get_profile(run.profile).num_envs)
    key = dict(method=run.method, task=run.task, seed=run.seed, profile=run.profile)
    row = leaderboard.result_row(summarise(records), episodes=run.episodes, updates=policy.meta["updates"],
                                 demos=resolve(run.method, run.profile).demos, device=device_name(),
                                 run_id=run.run_id(), code_version=run.code_version(), **key)
    return [row], leaderboard.viewpoint_rows(records, **key), [(records, policy.camera_set)]


def plan(args) -> list[Run]:
    """The runs the arguments ask for, in grid order."""
    methods = list(METHODS) if args.all or not args.methods else args.methods.split(",")
    task_names = list(TASKS) if args.all or not args.tasks else args.tasks.split(",")
    bad_m = [m for m in methods if m not in KNOWN_METHODS]
    if bad_m:
        raise ValueError(f"unknown method(s) {bad_m}: use {', '.join(KNOWN_METHODS)}")
    for t in task_names:
        tasks.env_id(t)
    return [Run(m, t, s, args.profile, args.episodes) for m in methods for t in task_names
            for s in range(args.seeds)]


def finished_ids(results: Path) -> set[str]:
    """Run ids already in the results CSV."""
    if not results.exists():
        return set()
    return set(leaderboard.read_results(results)["run_id"])


def outdated(results: Path, runs: list[Run]) -> list[str]:
    """Runs of `runs` whose key has a row of another run id (code, config or protocol changed), in words."""
    if not results.exists():
        return []
    rows = leaderboard.read_results(results)
    rows = rows[~rows.submission].set_index(["method", "task", "seed", "profile"])
    out = []
    for run in runs:
        key = (run.method, run.task, run.seed, run.profile)
        if key in rows.index and rows.loc[key, "run_id"] != run.run_id():
            old, new = rows.loc[key, "code_version"] or "none", run.code_version()
            change = f"code_version {old} -> {new}" if old != new else "config, episodes or task version"
            out.append(f"{run.method}/{run.task}/seed{run.seed}/{run.profile}: {change}")
    return out


def write_rows(results: Path, rows: list[dict], views: list[dict], recorded: Recorded) -> None:
    """Write each row's per-episode records, upsert the result rows (and the viewpoint rows when there are
    any), then remove the records of the rows they replaced."""
    for row, (records, camera_set) in zip(rows, recorded, strict=True):
        episodes.write_records(episodes.records_path(results, row["profile"], row["run_id"]), records,
                               method=row["method"], task=row["task"], seed=row["seed"],
                               submission=row["submission"], camera_set=camera_set, profile=row["profile"],
                               run_id=row["run_id"])
    replaced = []
    if results.exists():
        old = leaderboard.read_results(results)
        keys = {tuple(r[k] for k in leaderboard.RESULTS_KEY) for r in rows}
        replaced = [(r.profile, r.run_id) for r in old.itertuples()
                    if tuple(getattr(r, k) for k in leaderboard.RESULTS_KEY) in keys]
    leaderboard.upsert_rows(results, rows)
    if views:
        leaderboard.upsert_viewpoints(results.with_name("viewpoints.csv"), views)
    kept = {(r["profile"], r["run_id"]) for r in rows}
    for profile, run_id in replaced:
        if (profile, run_id) not in kept:
            episodes.records_path(results, profile, run_id).unlink(missing_ok=True)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m ota_skill.bench", description=__doc__.splitlines()[0])
    p.add_argument("--all", action="store_true", help="every method in baselines/ on every task")
    p.add_argument("--tasks", help="comma-separated task names")
    p.add_argument("--methods", help="comma-separated method names")
    p.add_argument("--seeds", type=int, help="training seeds per (method, task) (default: the profile's, "
                   f"{ {p: q.seeds for p, q in PROFILES.items()} })")
    p.add_argument("--profile", choices=PROFILES, default="quick")
    p.add_argument("--episodes", type=int, help="evaluation episodes per seed (default: the profile's, "
                   f"{ {p: q.episodes for p, q in PROFILES.items()} })")
    p.add_argument("--executor", choices=("local", "ray"), default="local")
    p.add_argument("--ray-address", help="address of an existing Ray cluster (default: a local instance)")
    p.add_argument("--wandb", action="store_true", help="log training runs to wandb (offline unless logged in)")
    p.add_argument("--submission", help="evaluate a community submission folder instead of training")
    p.add_argument("--resume", action="store_true",
                   help="with --submission: continue an interrupted evaluation from its per-episode records")
    p.add_argument("--results", default="leaderboard/results.csv")
    p.add_argument("--runs", default="runs", help="root of the training run directories")
    p.add_argument("--video", action="store_true",
                   help="also film every episode evaluated, into <runs>/videos/<profile>/<task>/<method>/seed<k>/")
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
        import os
        os.environ.setdefault("WANDB_MODE", "offline")
    results = Path(args.results)
    if args.submission:
        from ota_skill.submissions import SubmissionError
        from ota_skill.submissions.evaluation import discard_partials, evaluate_submission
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
        todo = [r for r in runs if r.run_id() not in done]
        est = len(todo) * PROFILES[args.profile].seconds_per_run
        print(f"plan: {len(runs)} runs ({len(runs) - len(todo)} already finished), profile {args.profile}, "
              f"{runs[0].episodes} episodes per seed, executor {args.executor}; "
              f"estimated {est / 60:.0f} min", flush=True)
        for line in outdated(results, todo):
            print(f"redo (its row is of other code or settings): {line}", flush=True)
        if args.video and len(todo) < len(runs):
            print(f"--video films the runs evaluated now; film a finished one with `python -m ota_skill.evaluate "
                  f"--run {Path(args.runs) / '<profile>/<task>/<method>/seed<k>'} --video <folder>`", flush=True)
        t0 = time.time()
        for rows, views, recorded in tqdm(run_all(todo, args), total=len(todo), desc="runs", unit="run"):
            write_rows(results, rows, views, recorded)
        print(f"bench: {len(todo)} runs in {(time.time() - t0) / 60:.1f} min")
    md = leaderboard.render(results, results.parent)
    print(md.read_text().split("\n## ", 2)[1] if "\n## " in md.read_text() else md.read_text())
    return 0


def run_all(runs: list[Run], args):
    """Yield each run's rows as it finishes, locally in order or as Ray tasks."""
    if args.executor == "local":
        for run in runs:
            yield execute(run, args.runs, args.wandb, args.video)
        return
    import ray
    ray.init(address=args.ray_address, ignore_reinit_error=True, log_to_driver=False)
    # a paper run takes one GPU wherever the cluster has them (the driver itself may have none)
    gpus = 1 if args.profile == "paper" and ray.cluster_resources().get("GPU", 0) > 0 else 0
    remote = ray.remote(num_cpus=1, num_gpus=gpus)(execute)
    pending = [remote.remote(run, str(Path(args.runs).resolve()), args.wandb, args.video) for run in runs]
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        yield ray.get(ready[0])


if __name__ == "__main__":
    # Run the importable module's main, so that what Ray pickles (`execute`, `Run`) refers to
    # `ota_skill.bench`, which its workers can import, not to this `__main__`.
    from ota_skill.bench import main as _main

    sys.exit(_main())
