"""What each of quick's departures from the released TD settings buys, measured side by side.

Run: python3 benchmarks/quick_levers.py [--tasks press_switch open_drawer unplug_charger] [--out benchmarks/results]
Trains Ours at quick's scale (`ota_skill.training.profiles`) once per variant and task, seed 0, with the variant's TD
settings, then scores the last checkpoint as `benchmarks/learning_curve.py` does: held-out keyframe accuracy
(demo seeds 30-39; each layer's position within one voxel, for the final waypoint and the others apart) and
10 episodes of the benchmark's protocol (its seed-0 env seeds). Variants, each adding one change:

  released-td   1-step TD, L1 weight 1.0 (the released settings at quick's scale)
  n-step        10-step returns (along demo chains and online episodes), L1 weight 1.0
  quick         10-step returns and L1 weight 0.3: the `quick` profile

The executor's rule (blocked motions go on; only invalid actions end an episode) is measured on the `quick`
checkpoint by evaluating it a second time with ``strict_execution=True`` (the old rule: any target not
reached ends the episode). Runs go two at a time with one torch thread each, as ``bench --executor ray``
runs the grid on 2 cores (the thread count changes a run's numerics, and at this scale its outcome). Writes
``quick_levers.csv`` (one row per task and variant) and prints it as a markdown table.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pandas as pd

VARIANTS = {
    "released-td": {"n_step": 1, "l1_lambda": 1.0},
    "n-step": {"n_step": 10, "l1_lambda": 1.0},
    "quick": {},
}
"""Variant -> MethodConfig overrides on top of the quick profile."""
SCORES = {"nbp/voxel_within_1": "nbp_within_1", "nbp/final/voxel_within_1": "nbp_final_within_1",
          "nbp/other/voxel_within_1": "nbp_other_within_1", "nbv/voxel_within_1": "nbv_within_1",
          "nbv/other/voxel_within_1": "nbv_other_within_1", "eval/sr": "sr", "eval/el": "el", "eval/ef": "ef",
          "eval/to": "to"}
"""learning_curve.py's keys -> this table's columns."""
HERE = Path(__file__).resolve().parent


def train_variant(task: str, variant: str, updates: int, root: Path) -> dict:
    """One learning_curve run (one check, at the end) in a one-thread subprocess; its scores."""
    sets = [f"{k}={json.dumps(v)}" for k, v in VARIANTS[variant].items()]
    run_root = root / variant
    cmd = [sys.executable, str(HERE / "learning_curve.py"), "--task", task, "--updates", str(updates),
           "--every", str(updates), "--episodes", "10", "--run-dir", str(run_root), *(["--set", *sets] if sets else [])]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    began = time.time()
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True).stdout
    last = json.loads([line for line in out.splitlines() if line.startswith("{")][-1])
    row = {"task": task, "variant": variant, **{c: last[k] for k, c in SCORES.items()},
           "wall_s": round(time.time() - began, 1)}
    if variant == "quick":
        run_dir = next(p for p in run_root.iterdir() if p.is_dir() and p.name.startswith(task))
        row.update(strict_evaluation(task, run_dir))
    return row


def strict_evaluation(task: str, run_dir: Path) -> dict:
    """SR and EF of a trained run under the old executor rule (``strict_execution=True``), same episodes."""
    import torch

    from ota_skill import tasks
    from ota_skill.agents.stack import load_policy
    from ota_skill.evaluation import evaluator, metrics
    torch.set_num_threads(1)
    policy = load_policy(run_dir)
    env = tasks.make(task, camera_set=policy.camera_set, render_backend="cpu", strict_execution=True)
    summary = metrics.summarise(evaluator.evaluate(policy, task, 0, 10, env=env))
    env.close()
    return {"strict_sr": summary["sr"], "strict_ef": summary["ef"]}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tasks", nargs="+", default=["press_switch", "open_drawer", "unplug_charger"])
    p.add_argument("--updates", type=int, default=None, help="updates per run (default: quick's)")
    p.add_argument("--runs", default="runs/quick_levers", help="root of the training runs")
    p.add_argument("--out", default=str(HERE / "results"), help="folder of quick_levers.csv")
    args = p.parse_args()
    from ota_skill.training.profiles import PROFILES
    updates = args.updates or PROFILES["quick"].overrides["updates"]
    jobs = [(t, v) for t in args.tasks for v in VARIANTS]
    with ThreadPoolExecutor(max_workers=2) as pool:
        rows = list(pool.map(lambda job: train_variant(*job, updates, Path(args.runs)), jobs))
    df = pd.DataFrame(rows)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    from ota_skill.utils.files import atomic_write_text
    atomic_write_text(out / "quick_levers.csv", df.to_csv(index=False, float_format="%.2f"))
    print(df.to_markdown(index=False, floatfmt=".2f"))


if __name__ == "__main__":
    main()
