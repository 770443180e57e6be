"""The scripted demos of every task, 30 seeds each: how many succeed, and how long recording them takes.

Run: python3 benchmarks/demo_success.py [--tasks T ...] [--episodes 30] [--out benchmarks/results/demo_success.csv]
Records (or reuses, from the demo cache ``OTA_DEMO_DIR``) seeds 0..episodes-1 of each task with
``ota_skill.demos.collection.collect``, the recording `python -m ota_skill.demos --all` makes (one env per
seed, rendered frames), and writes one row per task: successes, the failed seeds, the wall time (of recording
when the cache was cold) and the demos' code version. The suite's test reads the file
(``tests/test_layout.py``: at least 28 of 30 per task); its own demo test runs four seeds per task.
"""

from __future__ import annotations

import argparse
import time
from datetime import UTC, datetime
from pathlib import Path

import pandas as pd

from ota_skill import tasks
from ota_skill.demos.collection import collect
from ota_skill.demos.storage import DEFAULT_ROOT
from ota_skill.leaderboard.csv_rows import git_commit
from ota_skill.utils.files import atomic_write_text
from ota_skill.versions import task_version

PACKAGE_DIR = Path(tasks.__file__).resolve().parents[1]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tasks", nargs="*", default=list(tasks.TASK_IDS))
    p.add_argument("--episodes", type=int, default=30)
    p.add_argument("--root", default=str(DEFAULT_ROOT), help="demo cache (default: OTA_DEMO_DIR)")
    p.add_argument("--out", default="benchmarks/results/demo_success.csv")
    args = p.parse_args()
    commit, rows = git_commit(PACKAGE_DIR), []
    versions = {task: task_version(tasks.env_class(task)) for task in args.tasks}  # of the code loaded now
    for task in args.tasks:
        t0 = time.time()
        ok, failures = collect(task, args.episodes, root=args.root, quiet=True)
        rows.append(dict(task=task, episodes=args.episodes, successes=ok,
                         failed_seeds=" ".join(str(s) for s in sorted(failures)), seconds=round(time.time() - t0, 1),
                         code_version=versions[task], git_commit=commit,
                         date=datetime.now(UTC).isoformat(timespec="seconds")))
        print(f"{task}: {ok}/{args.episodes} ({rows[-1]['seconds']:.0f} s)", flush=True)
    out = Path(args.out)
    table = pd.DataFrame(rows)
    if out.exists():
        table = pd.concat([pd.read_csv(out).query("task not in @args.tasks"), table]).sort_values("task")
    atomic_write_text(out, table.to_csv(index=False))
    print(table.drop(columns=["git_commit", "date"]).to_markdown(index=False))


if __name__ == "__main__":
    main()
