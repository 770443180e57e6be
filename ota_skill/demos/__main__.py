"""``python -m ota_skill.demos --task open_drawer --episodes 30``: record (or reuse) scripted demos.

Shows a progress bar per task and prints ``success: k/N``; failing seeds are listed with the reason
and stored as failures only. Demos are cached by task, seed and task-code version.

``python -m ota_skill.demos export --task T --format {maniskill,lerobot} --out DIR``: the cached demos of a task as
a ManiSkill trajectory file or a LeRobot dataset (`ota_skill.demos.export`).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
import time

from ota_skill.names import TASKS
from ota_skill.utils.cli import prog

EXPORT = "export"
"""The subcommand that exports cached demos (`ota_skill.demos.export.cli`)."""


def parser() -> argparse.ArgumentParser:
    """The command line (light: the simulator loads after parsing)."""
    p = argparse.ArgumentParser(prog=prog("ota_skill.demos"), description=__doc__.splitlines()[0],
                                epilog=f"{prog('ota_skill.demos')} {EXPORT} --task T --format {{maniskill,lerobot}} "
                                       f"--out DIR: the cached demos as a ManiSkill trajectory file or a LeRobot "
                                       f"dataset ({prog('ota_skill.demos')} {EXPORT} --help)")
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--task", help=f"one of {', '.join(TASKS)}")
    which.add_argument("--all", action="store_true", help="every task")
    p.add_argument("--episodes", type=int, default=30, help="number of seeds (default 30)")
    p.add_argument("--first-seed", type=int, default=0, help="first demo seed (default 0)")
    p.add_argument("--out", default=None, help="demo cache folder (default $OTA_DEMO_DIR, else demos_cache)")
    p.add_argument("--force", action="store_true", help="re-record cached demos")
    return p


class _AboveTheBar(io.TextIOBase):
    """Standard output that prints each line above a tqdm progress bar (`tqdm.write`) rather than through it."""

    def __init__(self, stream):
        self.stream = stream

    def write(self, text: str) -> int:
        from tqdm import tqdm
        for line in text.splitlines():
            tqdm.write(line, file=self.stream)
        return len(text)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == [EXPORT]:
        from .export.cli import main as export_main
        return export_main(argv[1:])
    p = parser()
    args = p.parse_args(argv)
    if args.episodes < 1:
        p.error("--episodes must be >= 1")
    from tqdm import tqdm

    from ota_skill import tasks

    from .collection import collect
    from .storage import DEFAULT_ROOT

    names = list(tasks.TASK_IDS) if args.all else [args.task]
    try:
        [tasks.env_id(n) for n in names]
    except ValueError as e:
        p.error(str(e))
    out = args.out or str(DEFAULT_ROOT)
    for name in names:
        t0, ok, failures = time.time(), 0, {}
        seeds = range(args.first_seed, args.first_seed + args.episodes)
        with contextlib.redirect_stdout(_AboveTheBar(sys.stdout)):
            for seed in (bar := tqdm(seeds, desc=name, unit="demo", dynamic_ncols=True)):
                k, failed = collect(name, 1, seed, out, args.force)  # as collect(name, episodes): one env per seed
                ok, failures = ok + k, failures | failed
                bar.set_postfix(success=f"{ok}/{seed - args.first_seed + 1}")
        print(f"{name} success: {ok}/{args.episodes} ({time.time() - t0:.0f} s)")
        for seed, why in failures.items():
            print(f"  failed seed {seed}: {why}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
