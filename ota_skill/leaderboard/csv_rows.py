"""The rows `bench` and the submission evaluation add to ``results.csv`` and ``viewpoints.csv``: each result row
stamped with the package version, the git commit of the loaded code and the date."""
import datetime
import functools
import math
import subprocess
from pathlib import Path

from ota_skill import __version__
from ota_skill.evaluation.metrics import LOOKING, METRICS, EpisodeRecord
from ota_skill.leaderboard.schema import LOGGED_FIT, LeaderboardError

PACKAGE_DIR = Path(__file__).resolve().parents[1]
"""The `ota_skill` folder: in a checkout, the repository root is its parent."""


@functools.cache
def _git_commit() -> str:
    """`git_commit` of the checkout this process loaded, read once, when the first row is stamped.

    So a commit made while a long bench runs does not relabel rows produced by the code that was loaded.
    """
    return git_commit(PACKAGE_DIR)


def git_commit(package_dir: Path) -> str:
    """HEAD of the checkout holding `package_dir`, `+dirty` when tracked files inside it differ, or `unknown`.

    Only the package counts: the results a bench writes while it runs (`leaderboard/`, `benchmarks/results/`)
    are tracked files too, and do not make the code that produced them uncommitted. An installed wheel is no
    checkout, also when its environment lies inside some other git repository: `unknown` (`code_version`
    still says which code ran).
    """
    try:
        top, head, status = (subprocess.run(["git", *cmd], cwd=package_dir, capture_output=True, text=True, timeout=10)
                             for cmd in (["rev-parse", "--show-toplevel"], ["rev-parse", "HEAD"],
                                         ["status", "--porcelain", "--untracked-files=no", "--", "."]))
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"
    if head.returncode != 0 or top.returncode != 0 or Path(top.stdout.strip()).resolve() != package_dir.parent:
        return "unknown"
    return head.stdout.strip() + ("+dirty" if status.stdout.strip() else "")


def result_row(summary: dict[str, float], *, method: str, task: str, seed: int, profile: str, episodes: int,
               updates: int, demos: int, device: str, run_id: str, code_version: str, submission: bool = False,
               fit: dict[str, float] | None = None, train_scenes_sr: float = math.nan, notes: str = "") -> dict:
    """A `results.csv` row from one seed's `metrics.summarise`, stamped with versions, commit and date; `fit`, the
    `LOGGED_FIT` columns where the run scored them (`training.fit.logged_fit`); `train_scenes_sr`, the SR on the
    training scenes where the run measured it (`benchmark.grid.train_scenes_sr`)."""
    if missing := [m for m in METRICS + LOOKING if m not in summary]:
        raise LeaderboardError(f"result_row: the summary lacks {missing}; pass metrics.summarise(records)")
    return {"method": method, "task": task, "seed": seed, "profile": profile, "submission": submission,
            "episodes": episodes, **{m: summary[m] for m in METRICS + LOOKING},
            **{c: (fit or {}).get(c, math.nan) for c in LOGGED_FIT}, "train_scenes_sr": train_scenes_sr,
            "updates": updates, "demos": demos, "device": device, "package_version": __version__,
            "git_commit": _git_commit(), "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
            "run_id": run_id, "code_version": code_version, "notes": notes}


def viewpoint_rows(records: list[EpisodeRecord], *, method: str, task: str, seed: int, profile: str,
                   submission: bool = False) -> list[dict]:
    """`viewpoints.csv` rows for one seed's episodes (none for fixed cameras)."""
    key = {"method": method, "task": task, "seed": seed, "profile": profile, "submission": submission}
    return [{**key, "episode": e, "step": s, "theta": theta, "phi": phi, "success": r.success}
            for e, r in enumerate(records) for s, (theta, phi) in enumerate(r.viewpoints)]

