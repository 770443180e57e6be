"""The benchmark grid: every (method, task, seed) run trained (or reused), evaluated and written as leaderboard rows.

Each run is trained with `ota_skill.training.trainer` under one profile, evaluated under the fixed protocol of
`ota_skill.evaluation.evaluator` and written as one row of ``leaderboard/results.csv``, its chosen viewpoints and
its per-episode records (``leaderboard/episodes/<profile>/<run_id>.jsonl``, `ota_skill.evaluation.episodes`).
With ``video``, every episode it evaluates is also filmed (`ota_skill.evaluation.videos`) into
``<runs>/videos/<profile>/<task>/<method>/seed<k>/``. A run whose row already holds the same run id (a hash of
method config, task, seed, profile, episodes, package version, task-code version and training and evaluation code
versions, `ota_skill.versions`) is not repeated, and training resumes from its checkpoint, so an interrupted bench
picks up where it stopped. A row of other code or settings is redone, and the plan names each
(`outdated`); a run directory trained under other code is moved aside (`set_aside_if_stale`) and trained afresh,
and an evaluation-code change alone re-evaluates without retraining.

`run_all` runs the grid locally, one run after another, or as Ray tasks (``executor="ray"``); `execute` and `Run`
live here, in an importable module, so Ray's workers can unpickle them. The command line is ``python -m
ota_skill.bench`` (`ota_skill.bench`).
"""
from __future__ import annotations

import functools
import hashlib
import json
import math
import shutil
from dataclasses import dataclass
from pathlib import Path

import torch

from ota_skill import __version__, leaderboard, tasks
from ota_skill.agents.checkpoint import CHECKPOINT, kept_checkpoint, read_checkpoint
from ota_skill.agents.stack import load_policy
from ota_skill.demos.collection import collect
from ota_skill.demos.storage import DEFAULT_ROOT
from ota_skill.evaluation import episodes
from ota_skill.evaluation.evaluator import evaluate, run_episodes
from ota_skill.evaluation.metrics import EpisodeRecord, summarise
from ota_skill.names import KNOWN_METHODS, METHODS, TASKS
from ota_skill.names import run_dir as run_directory
from ota_skill.training.config import resolve, run_config
from ota_skill.training.demo_replay import demo_store
from ota_skill.training.fit import logged_fit
from ota_skill.training.profiles import get_profile
from ota_skill.training.trainer import train
from ota_skill.versions import row_version

Recorded = list[tuple[list[EpisodeRecord], str]]
"""Per results row, its episodes' records and the camera set they were evaluated with."""


@functools.cache
def _run_config(task: str, method: str, seed: int, profile: str) -> dict:
    """`training.config.run_config`, once per process: in the process that trains and evaluates (a Ray worker, too)."""
    return run_config(task, method, seed, profile)


@dataclass(frozen=True)
class Run:
    """One cell of the grid."""

    method: str
    task: str
    seed: int
    profile: str
    episodes: int

    def run_id(self, updates: int | None = None) -> str:
        """Hash of everything that determines this run's result: the training run's config, episodes, versions;
        with `updates`, of its evaluation at that earlier checkpoint (a profile's `eval_at`)."""
        c = self.config
        parts = [self.method, c["config"], self.task, self.seed, self.profile, self.episodes, __version__,
                 c["demo_version"], self.code_version()]
        blob = json.dumps(parts if updates is None else [*parts, updates], sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()[:12]

    def eval_at(self) -> list[int]:
        """The earlier update counts this run is also evaluated at (its profile's `eval_at` below its updates)."""
        return sorted(u for u in get_profile(self.profile).eval_at if u < self.config["config"]["updates"])

    def row_ids(self) -> list[str]:
        """The run ids of this run's rows: one per `eval_at` count, then the end of training's (`run_id()`)."""
        return [*(self.run_id(u) for u in self.eval_at()), self.run_id()]

    @property
    def config(self) -> dict:
        """The training run's `config.json` (`training.config.run_config`; read-only, taken once per process)."""
        return _run_config(self.task, self.method, self.seed, self.profile)

    def code_version(self) -> str:
        """The `code_version` of this run's row: training and evaluation code (`versions.row_version`)."""
        return row_version(self.config["code_version"])

    def run_dir(self, root: Path) -> Path:
        """Where the training run lives (`names.run_dir`)."""
        return run_directory(root, self.profile, self.task, self.method, self.seed)


def device_name() -> str:
    """The device a row is produced on, in words (on a CPU with the torch threads the run used: with
    ``--executor ray`` each run has one, and as many run side by side as there are cores)."""
    if torch.cuda.is_available():
        return f"cuda: {torch.cuda.get_device_name(0)}"
    import os
    threads = torch.get_num_threads()
    return f"cpu: {os.cpu_count()} cores, {threads} torch thread{'s' if threads > 1 else ''}"


def set_aside_if_stale(run: Run, run_dir: Path) -> None:
    """Move `run_dir` aside to `<dir>.stale` (replacing an older one) when it holds a training run of another config,
    task version or code version (the code changed since), or one past an `eval_at` count without the checkpoint it
    should have kept there, with a line that says what differs, so the run trains afresh."""
    if not (run_dir / CHECKPOINT).exists():
        return
    saved, current = json.loads((run_dir / "config.json").read_text()), run.config
    done = read_checkpoint(run_dir)[1]["updates"]
    unkept = [u for u in run.eval_at() if u <= done and not (run_dir / kept_checkpoint(u)).exists()]
    if saved != current or unkept:
        why = differences(saved, current) if saved != current else f"profile (no checkpoint kept at {unkept})"
        stale = run_dir.with_name(run_dir.name + ".stale")
        shutil.rmtree(stale, ignore_errors=True)
        run_dir.rename(stale)
        print(f"{run_dir}: trained under another {why}; moved to {stale.name}, retraining")


def is_finished(run_dir: Path) -> bool:
    """Whether `run_dir` holds a training run that finished (its checkpoint says so)."""
    return (run_dir / CHECKPOINT).exists() and bool(read_checkpoint(run_dir)[1].get("finished"))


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
    """Train (or resume / reuse) and evaluate one run, also at its profile's `eval_at` checkpoints (one results row
    and one set of records each, the end of training last; with the profile's `train_scenes`, each row also
    carries the SR on the training scenes, `train_scenes_sr`); returns its results and viewpoint rows (of the end of
    training) and its records."""
    scenes = train_scenes(run)
    run_dir = run.run_dir(Path(runs_root))
    set_aside_if_stale(run, run_dir)
    if not is_finished(run_dir):
        train(run.task, run.method, run.seed, run.profile, run_dir, resume=True, use_wandb=use_wandb, progress=False)
    key = dict(method=run.method, task=run.task, seed=run.seed, profile=run.profile)
    rows, recorded = [], []
    for updates in [*run.eval_at(), None]:  # the kept checkpoints, then the end of training
        policy = load_policy(run_dir, updates=updates)
        videos = None
        if video and updates is None:
            from ota_skill.evaluation.videos import video_dir
            videos = video_dir(runs_root, run.profile, run.task, run.method, run.seed)
        num_envs = get_profile(run.profile).num_envs
        records = evaluate(policy, run.task, run.seed, run.episodes, video_dir=videos, num_envs=num_envs)
        rows.append(leaderboard.result_row(summarise(records), episodes=run.episodes, updates=policy.meta["updates"],
                                           demos=resolve(run.method, run.profile).demos, device=device_name(),
                                           run_id=run.run_id(updates), code_version=run.code_version(),
                                           fit=logged_fit(run_dir, policy.meta["updates"]),
                                           train_scenes_sr=train_scenes_sr(policy, run.task, scenes, num_envs),
                                           **key))
        recorded.append((records, policy.camera_set))
    return rows, leaderboard.viewpoint_rows(records, **key), recorded


def train_scenes(run: Run) -> int:
    """The training scenes a run is also evaluated on at each of its rows (`Profile.train_scenes`); a `ValueError`
    where the profile asks for more than the demos the method trains on (a scene without a demo is no training
    scene)."""
    n, demos = get_profile(run.profile).train_scenes, resolve(run.method, run.profile).demos
    if n > demos:
        raise ValueError(f"profile {run.profile}: train_scenes {n} exceeds the {demos} demos {run.method} trains on; "
                         f"set train_scenes <= {demos}")
    return n


def train_scenes_sr(policy, task: str, scenes: int, num_envs: int = 1) -> float:
    """SR of closed-loop episodes on env seeds 0 .. scenes - 1, the scenes of the first `scenes` training demos (demo
    seed s is env seed s), on an env of its own built as `evaluator.evaluate` builds it; NaN without scenes. Their
    records are kept nowhere: these are not the protocol's evaluation seeds."""
    if scenes < 1:
        return math.nan
    backend = {} if torch.cuda.is_available() else {"render_backend": "cpu"}  # as `evaluator.evaluate` builds it
    if num_envs > 1:
        backend["sim_backend"] = "physx_cuda"
    env = tasks.make(task, camera_set=policy.camera_set, num_envs=num_envs, **backend)
    try:
        return summarise(run_episodes(env, policy, list(range(scenes))))["sr"]
    finally:
        env.close()


def plan(args) -> list[Run]:
    """The runs the arguments ask for, in grid order (a `ValueError` for an unknown method or task, or a profile
    asking for more training scenes than a method's demos, `train_scenes`)."""
    methods = list(METHODS) if args.all or not args.methods else args.methods.split(",")
    task_names = list(TASKS) if args.all or not args.tasks else args.tasks.split(",")
    bad_m = [m for m in methods if m not in KNOWN_METHODS]
    if bad_m:
        raise ValueError(f"unknown method(s) {bad_m}: use {', '.join(KNOWN_METHODS)}")
    for t in task_names:
        tasks.env_id(t)
    runs = [Run(m, t, s, args.profile, args.episodes) for m in methods for t in task_names for s in range(args.seeds)]
    for run in runs:
        train_scenes(run)
    return runs


DEMO_SECONDS = 5.0
"""Seconds to record one scripted demo on one core (an env of its own per seed, `demos.collection`): 240 demos of
the 8 tasks took 10.2 min as two processes of four tasks on the 2 cores (2.5-7.2 s a demo per task, 5.0 on
average)."""


def missing_demos(runs: list[Run], root=DEFAULT_ROOT) -> dict[str, int]:
    """Per task of `runs` whose demo cache lacks some of the seeds its runs train on or score their fit on
    (`Profile.fit_heldout`), how many seeds its runs take (`record_demos` records the missing ones before the runs,
    so no two runs record the same demos)."""
    need: dict[str, int] = {}
    for run in runs:
        seeds = resolve(run.method, run.profile).demos + get_profile(run.profile).fit_heldout
        need[run.task] = max(need.get(run.task, 0), seeds)
    return {task: n for task, n in need.items() if not all(demo_store(task, root).has(s) for s in range(n))}


def record_demos(missing: dict[str, int], executor: str, ray_address: str | None = None) -> None:
    """Record the demos `missing_demos` names, one task per worker with Ray, else one task after another."""
    if executor == "local" or len(missing) < 2:
        for task, n in missing.items():
            collect(task, n, quiet=True)
        return
    import ray
    ray.init(address=ray_address, ignore_reinit_error=True, log_to_driver=False)
    ray.get([ray.remote(num_cpus=1)(collect).remote(task, n, quiet=True) for task, n in missing.items()])


def resumed_share(run: Run, runs_root: Path) -> float:
    """The share of a run's updates its checkpoint holds (0 without one, or for one of other code or config)."""
    run_dir = run.run_dir(runs_root)
    if not (run_dir / CHECKPOINT).exists() or json.loads((run_dir / "config.json").read_text()) != run.config:
        return 0.0
    return read_checkpoint(run_dir)[1]["updates"] / run.config["config"]["updates"]


def estimate_seconds(todo: list[Run], runs_root: Path, workers: int, missing: dict[str, int]) -> float:
    """Wall seconds the plan should take on `workers` cores: each run at its profile's measured `seconds_per_run`
    (a run resumed from a checkpoint for the share of its updates still to do), plus `DEMO_SECONDS` per demo
    seed to record first (a missing seed is counted as every seed of its task: the cache is per seed, the cost
    per task is what matters here). `seconds_per_run` was measured without training-scene episodes
    (`Profile.train_scenes`), which are not counted either."""
    runs = sum(get_profile(r.profile).seconds_per_run * (1 - resumed_share(r, runs_root)) for r in todo)
    return (runs + DEMO_SECONDS * sum(missing.values())) / max(workers, 1)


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
    by_run = ["method", "task", "seed", "profile"]  # each run's row at its most updates, not its checkpoints' rows
    rows = rows[~rows.submission].sort_values("updates", kind="stable").drop_duplicates(by_run, keep="last")
    rows = rows.set_index(by_run)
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
