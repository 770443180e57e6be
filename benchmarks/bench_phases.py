"""Where a benchmark run's time goes: setup, the update loop and the evaluation, per method and task.

Run: python3 benchmarks/bench_phases.py [--tasks press_switch,open_drawer] [--methods ours,...] [--profile quick]
     [--seed 0] [--out benchmarks/results/phases.csv]
Each (method, task) is trained from scratch in a fresh run
directory (`training.trainer.train`, demos from the cache) and evaluated on the profile's episodes
(`evaluation.evaluator.evaluate`, the benchmark's seeds), as `bench` runs it, in this one process with one torch
thread. Per phase it records wall seconds and CPU seconds of the process (all its threads: the software renderer's
included): `setup` is everything before the first update (envs, demos -> replay), `updates` the training loop
(updates and the online episodes between them), `evaluation` building the evaluation env and its episodes. One env
is made (and closed) before the first run, so that no run pays for creating the process's render system (as in a
grid, whose workers each make it once). The yardstick is `other_share`: the share of the run's CPU seconds that is
not the update loop (the learning-per-CPU-second issue's target: under 0.25); `views_rendered_mb` is what the run
added to the demos' fixed-camera view cache (0: every view it trained on was cached, as for all but a grid's first
run of a task and camera). CPU seconds are what a shared machine
disturbs least; wall seconds are only comparable between runs on an idle machine. One row per run is appended to
`--out` (atomically rewritten) as soon as it finishes, with the code's commit.
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
import time
from pathlib import Path

import pandas as pd
import torch

from ota_skill.agents.stack import load_policy
from ota_skill.demos.storage import DEFAULT_ROOT
from ota_skill.evaluation.evaluator import evaluate
from ota_skill.names import METHODS
from ota_skill.training.envs import make_env
from ota_skill.training.profiles import PROFILES, get_profile
from ota_skill.training.trainer import train
from ota_skill.utils.files import atomic_write_text


class Clock:
    """Wall and process-CPU seconds since the last `lap`."""

    def __init__(self):
        self.wall, self.cpu = time.perf_counter(), time.process_time()

    def lap(self) -> tuple[float, float]:
        """(wall, cpu) seconds since construction or the previous lap."""
        wall, cpu = time.perf_counter(), time.process_time()
        out = (wall - self.wall, cpu - self.cpu)
        self.wall, self.cpu = wall, cpu
        return out


def view_cache_bytes(task: str, demo_dir: str) -> int:
    """Bytes of the fixed-camera renders of `task`'s demos cached under `demo_dir` (`demos.views`)."""
    return sum(f.stat().st_size for f in Path(demo_dir, task).glob("*/views/*/*.h5"))


def timed_run(task: str, method: str, profile: str, seed: int, demo_dir: str) -> dict:
    """Train and evaluate one run; its phase times (s), success rate and how much it added to the view cache."""
    updates: list[tuple[float, float]] = []
    cached = view_cache_bytes(task, demo_dir)

    def on_event(event: str, counters: dict) -> None:
        if event == "update":
            updates.append((time.perf_counter(), time.process_time()))

    with tempfile.TemporaryDirectory() as tmp:
        clock = Clock()
        start = (clock.wall, clock.cpu)
        run_dir = train(task, method, seed, profile, Path(tmp) / "run", demo_root=demo_dir, progress=False,
                        callback=on_event)
        trained = clock.lap()
        policy = load_policy(run_dir)
        records = evaluate(policy, task, seed, get_profile(profile).episodes)
        evaluation = clock.lap()
    # the first update event ends setup + one update: take that update at the loop's mean update time
    n = len(updates)
    per_update = [(updates[-1][k] - updates[0][k]) / max(n - 1, 1) for k in (0, 1)]
    setup = [updates[0][k] - start[k] - per_update[k] for k in (0, 1)]
    loop = [trained[k] - setup[k] for k in (0, 1)]
    total_cpu = trained[1] + evaluation[1]
    return {"task": task, "method": method, "profile": profile, "seed": seed, "updates": n,
            "setup_wall_s": setup[0], "updates_wall_s": loop[0], "evaluation_wall_s": evaluation[0],
            "setup_cpu_s": setup[1], "updates_cpu_s": loop[1], "evaluation_cpu_s": evaluation[1],
            "other_share": (total_cpu - loop[1]) / total_cpu,
            "success_rate": sum(r.success for r in records) / len(records),
            "views_rendered_mb": (view_cache_bytes(task, demo_dir) - cached) / 2**20}


def git_commit() -> str:
    """The checkout's commit, `+dirty` when the package has uncommitted changes."""
    def git(*a):
        return subprocess.run(["git", *a], capture_output=True, text=True).stdout.strip()
    return git("rev-parse", "--short", "HEAD") + ("+dirty" if git("status", "--porcelain", "ota_skill") else "")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tasks", default="press_switch,open_drawer", help="comma-separated task names")
    p.add_argument("--methods", default=",".join(METHODS), help="comma-separated method names (default: all 8)")
    p.add_argument("--profile", default="quick", choices=sorted(PROFILES))
    p.add_argument("--seed", type=int, default=0, help="training seed (the evaluation seeds follow it)")
    p.add_argument("--demo-dir", default=str(DEFAULT_ROOT), help="demo cache")
    p.add_argument("--out", default="benchmarks/results/phases.csv", help="CSV the rows are appended to")
    args = p.parse_args()
    torch.set_num_threads(1)
    out = Path(args.out)
    commit = git_commit()
    make_env(args.tasks.split(",")[0], "front").close()  # the process's render system, held from here on
    for task in args.tasks.split(","):
        for method in args.methods.split(","):
            row = {"git_commit": commit, **timed_run(task, method, args.profile, args.seed, args.demo_dir)}
            print(" ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()), flush=True)
            rows = pd.concat([pd.read_csv(out), pd.DataFrame([row])]) if out.exists() else pd.DataFrame([row])
            atomic_write_text(out, rows.to_csv(index=False, float_format="%.4g"))


if __name__ == "__main__":
    main()
