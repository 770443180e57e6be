"""``python -m ota_skill.vor --task <name> | --all``: the paper's Viewpoint Occlusion Rate of each fixed camera.

The command line of `ota_skill.benchmark.vor` (what VOR is and how it is measured): writes ``<out>/vor.csv`` and
the bar chart ``<out>/vor.png`` (the paper's Fig. 4), which the task cards (`ota_skill.tasks.cards`) cite.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ota_skill.names import TASKS
from ota_skill.utils.cli import prog


def parser() -> argparse.ArgumentParser:
    """The command line (light: the simulator loads after parsing)."""
    p = argparse.ArgumentParser(prog=prog("ota_skill.vor"), description=__doc__.splitlines()[0])
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--task", help=f"one of {', '.join(TASKS)}")
    which.add_argument("--all", action="store_true", help="every task")
    p.add_argument("--demos", type=int, default=30, help="demonstrations per task (paper: 100; default 30)")
    p.add_argument("--demo-dir", default=None,
                   help="demo cache, recorded into where demos are missing (default $OTA_DEMO_DIR, else demos_cache)")
    p.add_argument("--out", default="tasks/vor", help="folder for vor.csv and vor.png (default %(default)s)")
    return p


def main(argv=None) -> int:
    p = parser()
    args = p.parse_args(argv)
    import pandas as pd
    from tqdm import tqdm

    from ota_skill import tasks
    from ota_skill.benchmark.vor import FIXED, keyframe_entropies, plot, vor_table
    from ota_skill.demos.storage import DEFAULT_ROOT
    from ota_skill.utils.files import atomic_write

    names = list(tasks.TASK_IDS) if args.all else [args.task]
    try:
        [tasks.env_id(n) for n in names]
    except ValueError as e:
        p.error(str(e))
    demo_dir = args.demo_dir or str(DEFAULT_ROOT)
    with tqdm(total=len(names) * args.demos, unit="demo", dynamic_ncols=True) as bar:
        vor = vor_table(pd.concat([keyframe_entropies(n, args.demos, demo_dir, bar) for n in names]))
    out = Path(args.out)
    atomic_write(out / "vor.csv", lambda f: f.write(vor.to_csv(index=False).encode()))
    plot(vor, out / "vor.png")
    print(vor.pivot(index="task", columns="camera", values="normalised")[[*FIXED, "demo"]].round(3).to_string())
    return 0


if __name__ == "__main__":
    sys.exit(main())
