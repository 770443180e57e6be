"""``python -m ota_skill.demos export --task T --format {maniskill,lerobot} --out DIR``: the cached demos of a task
in a format the field's tools read (`ota_skill.demos.export`)."""

from __future__ import annotations

import argparse
import time

from ota_skill.names import TASKS
from ota_skill.utils.cli import run_command

from ..storage import DEFAULT_ROOT
from . import DEFAULT_OBS_MODE, FORMATS, ExportError

DESCRIPTION = ("Export the cached successful demos of a task: --format maniskill writes one ManiSkill trajectory "
               "file (DIR/trajectory.<obs mode>.pd_joint_pos.physx_cpu.h5 + .json) that "
               "mani_skill.trajectory.replay_trajectory replays; --format lerobot a LeRobot dataset (format v3.0, "
               "PNG frames) in DIR, which must not exist. Each demo is played again from its seed and the result "
               "checked against the cache (states and pictures bit for bit) before anything is written. "
               "See docs/train-your-own-policy.md.")


def parser() -> argparse.ArgumentParser:
    """The export command line."""
    p = argparse.ArgumentParser(prog="python -m ota_skill.demos export", description=DESCRIPTION)
    p.add_argument("--task", required=True, choices=TASKS, metavar="TASK", help=f"one of {', '.join(TASKS)}")
    p.add_argument("--format", required=True, choices=FORMATS, help="maniskill (HDF5 + JSON) or lerobot (parquet)")
    p.add_argument("--out", required=True, help="the folder to write into")
    p.add_argument("--demo-dir", default=str(DEFAULT_ROOT), help="demo cache folder (default %(default)s)")
    p.add_argument("--episodes", type=int, default=None, help="export the first N cached successes (default: all)")
    p.add_argument("--obs-mode", default=DEFAULT_OBS_MODE,
                   help="maniskill: the observations stored (ManiSkill obs mode, default %(default)s); lerobot "
                        "always stores the state vector and the active camera's RGB")
    return p


def main(argv: list[str] | None = None) -> int:
    """Run the export; 0 once written, 2 with a one-line error (no cached demos, a differing cache, ...)."""
    args = parser().parse_args(argv)
    if args.episodes is not None and args.episodes < 1:
        parser().error("--episodes must be >= 1")
    return run_command("export", (ExportError, FileExistsError, ImportError), lambda: _export(args))


def _export(args) -> int:
    """Export as the arguments ask; 0 once written."""
    t0 = time.time()
    if args.format == "maniskill":
        from .maniskill import export_maniskill
        path = export_maniskill(args.task, args.out, args.demo_dir, args.episodes, args.obs_mode, quiet=False)
        print(f"wrote {path} and {path.with_suffix('.json').name} ({time.time() - t0:.0f} s); replay it with: "
              f"python3 -m mani_skill.trajectory.replay_trajectory --traj-path '{path}' -o state --save-traj")
    else:
        from .lerobot import export_lerobot
        path = export_lerobot(args.task, args.out, args.demo_dir, args.episodes, quiet=False)
        print(f"wrote the LeRobot dataset {path} ({time.time() - t0:.0f} s); load it with LeRobot: "
              f"LeRobotDataset('local/{args.task}', root='{path}')")
    return 0
