"""``python -m ota_skill.demos --task open_drawer --episodes 30``: record (or reuse) scripted demos.

Prints one line per seed and ``success: k/N``; failing seeds are listed with the reason
and stored as failures only. Demos are cached by task, seed and task-code version.

``python -m ota_skill.demos export --task T --format {maniskill,lerobot} --out DIR``: the cached demos of a task as
a ManiSkill trajectory file or a LeRobot dataset (`ota_skill.demos.export`).
"""

from __future__ import annotations

import argparse
import sys
import time

from ota_skill import tasks

from .collection import collect
from .storage import DEFAULT_ROOT

EXPORT = "export"
"""The subcommand that exports cached demos (`ota_skill.demos.export.cli`)."""


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == [EXPORT]:
        from .export.cli import main as export_main
        return export_main(argv[1:])
    p = argparse.ArgumentParser(prog="python -m ota_skill.demos", description=__doc__.splitlines()[0],
                                epilog=f"python -m ota_skill.demos {EXPORT} --task T --format {{maniskill,lerobot}} "
                                       f"--out DIR: the cached demos as a ManiSkill trajectory file or a LeRobot "
                                       f"dataset (python -m ota_skill.demos {EXPORT} --help)")
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--task", help=f"one of {', '.join(tasks.TASK_IDS)}")
    which.add_argument("--all", action="store_true", help="every task")
    p.add_argument("--episodes", type=int, default=30, help="number of seeds (default 30)")
    p.add_argument("--first-seed", type=int, default=0, help="first demo seed (default 0)")
    p.add_argument("--out", default=str(DEFAULT_ROOT), help="demo cache folder (default %(default)s)")
    p.add_argument("--force", action="store_true", help="re-record cached demos")
    args = p.parse_args(argv)
    if args.episodes < 1:
        p.error("--episodes must be >= 1")
    names = list(tasks.TASK_IDS) if args.all else [args.task]
    try:
        [tasks.env_id(n) for n in names]
    except ValueError as e:
        p.error(str(e))
    for name in names:
        t0 = time.time()
        ok, failures = collect(name, args.episodes, args.first_seed, args.out, args.force)
        print(f"{name} success: {ok}/{args.episodes} ({time.time() - t0:.0f} s)")
        for seed, why in failures.items():
            print(f"  failed seed {seed}: {why}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
