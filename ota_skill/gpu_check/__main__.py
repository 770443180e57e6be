"""``python -m ota_skill.gpu_check [--cpu]``: the GPU check's command line (what it runs: `ota_skill.gpu_check`).

With the hidden ``--part KIND --kwargs JSON`` it is one part's child process: it runs `measurements.PARTS[KIND]`
and hands back its JSON result on one stdout line (`check.RESULT_MARK`).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from ota_skill.gpu_check.check import BUDGET_S, CPU_UPDATES, GPU_UPDATES, PACKAGE_PARENT, RESULT_MARK, Check, run_check
from ota_skill.gpu_check.measurements import PARTS
from ota_skill.utils.cli import prog


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog=prog("ota_skill.gpu_check"),
                                description="every GPU path checked in one run, written as one JSON report")
    p.add_argument("--cpu", action="store_true", help="the same steps on this machine at num_envs 1, smoke profile")
    p.add_argument("--out", default=os.path.join(os.environ.get("OUT", "."), "gpu_check.json"),
                   help="the JSON report (default $OUT/gpu_check.json, else ./gpu_check.json)")
    p.add_argument("--budget-s", type=float, default=None,
                   help=f"wall-time budget of all parts (default {BUDGET_S[True]:.0f} GPU, {BUDGET_S[False]:.0f} CPU)")
    p.add_argument("--updates", type=int, default=None, help=f"training updates (default {GPU_UPDATES} GPU, "
                                                             f"{CPU_UPDATES} CPU)")
    p.add_argument("--demo-dir", default=None, help="demo cache (default $OTA_DEMO_DIR, else ./demos_cache)")
    p.add_argument("--install-report", default=None, help="JSON written by scripts/gpu_check.sh's install step")
    p.add_argument("--part", choices=sorted(PARTS), help=argparse.SUPPRESS)
    p.add_argument("--kwargs", default="{}", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.part:
        print(RESULT_MARK + json.dumps(PARTS[args.part](**json.loads(args.kwargs)), default=str), flush=True)
        return 0
    if args.updates is not None and args.updates < 2:
        p.error("--updates must be >= 2 (the time per update is taken between the first and the last)")
    repo = PACKAGE_PARENT
    demo_dir = str(Path(args.demo_dir or os.environ.get("OTA_DEMO_DIR", "demos_cache")).resolve())
    check = Check(gpu=not args.cpu, out=Path(args.out), budget_s=args.budget_s or BUDGET_S[not args.cpu], repo=repo,
                  demo_dir=demo_dir, updates=args.updates or (CPU_UPDATES if args.cpu else GPU_UPDATES),
                  install=json.loads(Path(args.install_report).read_text()) if args.install_report else None)
    report = run_check(check)
    bad = [s["part"] for s in report["skipped"] if s["part"] not in ("install", "rendering")]
    print(f"gpu_check: report {check.out} ({report['wall_s']:.0f} s); not done: {bad or 'none'}")
    return 0 if not bad else 1


if __name__ == "__main__":
    sys.exit(main())
