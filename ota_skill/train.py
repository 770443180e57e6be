"""``python -m ota_skill.train --task open_drawer --method ours --seed 0 [--profile quick]``: one training run.

The command line of the trainer (`ota_skill.training.trainer`, whose docstring says what a run does and writes);
the run goes to ``runs/<profile>/<task>/<method>/seed<k>`` (`ota_skill.names.run_dir`) unless ``--run-dir`` says
otherwise. ``--accuracy A-B`` then scores the trained policy on the keyframe actions of demo seeds A..B
(`ota_skill.training.accuracy`) and writes ``accuracy.json`` beside the checkpoint.
"""

from __future__ import annotations

import argparse
import json
import sys

from ota_skill.names import RUN_LAYOUT, RUNS_ROOT, TASKS
from ota_skill.training.profiles import PROFILES
from ota_skill.utils.cli import prog


def parser() -> argparse.ArgumentParser:
    """The command line (light: the simulator and torch load after parsing)."""
    p = argparse.ArgumentParser(prog=prog("ota_skill.train"), description=__doc__.splitlines()[0])
    p.add_argument("--task", required=True, help=f"one of {', '.join(TASKS)}")
    p.add_argument("--method", required=True, help="a baselines/<method>.json name (ota_skill.names)")
    p.add_argument("--seed", type=int, default=0, help="run seed (default 0)")
    p.add_argument("--profile", default="quick", choices=sorted(PROFILES), help="scale (default quick)")
    p.add_argument("--run-dir", default=None, help=f"run directory (default {RUNS_ROOT}/{RUN_LAYOUT})")
    p.add_argument("--resume", action="store_true", help="continue the run in --run-dir from its checkpoint")
    p.add_argument("--wandb", action="store_true", help="also log to wandb (offline unless logged in)")
    p.add_argument("--demo-dir", default=None, help="demo cache (default $OTA_DEMO_DIR, else demos_cache)")
    p.add_argument("--device", default=None, help="torch device (default cuda if available, else cpu)")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads (default torch's)")
    p.add_argument("--accuracy", default=None, metavar="A-B",
                   help="after training, score the keyframe actions of demo seeds A..B; writes accuracy.json")
    return p


def main(argv=None) -> int:
    p = parser()
    args = p.parse_args(argv)
    import torch

    from ota_skill.agents.stack import load_policy
    from ota_skill.demos.storage import DEFAULT_ROOT
    from ota_skill.training.accuracy import keyframe_accuracy
    from ota_skill.training.trainer import train
    from ota_skill.utils.files import atomic_write_text

    demo_dir = args.demo_dir or str(DEFAULT_ROOT)
    if args.threads:
        torch.set_num_threads(args.threads)
    try:
        run_dir = train(args.task, args.method, args.seed, args.profile, args.run_dir, args.resume, args.wandb,
                        demo_dir, args.device)
    except (ValueError, FileExistsError) as e:
        p.error(str(e))
    print(f"run: {run_dir}")
    if args.accuracy:
        lo, hi = (int(x) for x in args.accuracy.split("-"))
        acc = keyframe_accuracy(load_policy(run_dir, args.device), args.task, list(range(lo, hi + 1)), demo_dir)
        atomic_write_text(run_dir / "accuracy.json", json.dumps(acc, indent=1))
        print(json.dumps(acc, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
