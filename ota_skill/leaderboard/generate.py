"""`render` writes `LEADERBOARD.md` and its figures from the CSVs and records, deterministically (no dates, fixed
order, fixed PNG metadata); `check` compares what is committed with a fresh `render`."""
import tempfile
from collections.abc import Sequence
from pathlib import Path

from ota_skill.leaderboard.compute import compute_points, compute_section, main_rows
from ota_skill.leaderboard.figures import (
    FIGURE_PREFIXES,
    FIGURE_TOLERANCE,
    compute_figure,
    looking_figure,
    proportion_figure,
    viewpoint_figure,
)
from ota_skill.leaderboard.legend import LEGEND
from ota_skill.leaderboard.schema import PROFILES
from ota_skill.leaderboard.sections import profile_section
from ota_skill.leaderboard.store import read_records, read_results, read_viewpoints
from ota_skill.leaderboard.submission_info import submissions_section
from ota_skill.names import TASKS
from ota_skill.utils.files import atomic_write_text

GRIDS = ("benchmarks/results/four_seeds.csv",)
"""Results files of grids with more seeds on fewer tasks, relative to the repository root (the folder above the
results file's): each is a block of its own in its profile's section, where it exists."""
SUBMISSIONS = "submissions"
"""The submissions' folders, beside the results file: their manifests say what each observes."""


def grid_results(results_csv: Path, grids: Sequence[str | Path] | None) -> list[tuple[str, Path, object, dict]]:
    """(title, file as named, rows, records) of each grid file; `None`: the `GRIDS` that exist."""
    root = results_csv.resolve().parent.parent
    named = [Path(g) for g in GRIDS if (root / g).exists()] if grids is None else [Path(g) for g in grids]
    out = []
    for name in named:
        path = name if name.is_absolute() or grids is not None else root / name
        rows = read_results(path)
        seeds = "/".join(str(n) for n in sorted(set(rows.groupby(["method", "task"]).seed.nunique())))
        tasks = [t for t in TASKS if t in set(rows.task)]
        title = f"Table I with {seeds} training seeds on {len(tasks)} tasks ({', '.join(tasks)})"
        out.append((title, name, rows, read_records(rows, path)))
    return out


def render(results_csv: str | Path, out_dir: str | Path, viewpoints_csv: str | Path | None = None,
           grids: Sequence[str | Path] | None = None) -> Path:
    """Write `LEADERBOARD.md` and `figures/` under `out_dir` from the CSVs and records; returns the markdown path.

    `viewpoints_csv` defaults to `viewpoints.csv` beside `results_csv` and may be absent; so may the records and
    the submissions' folders. `grids`: results files of grids with more seeds (default: the `GRIDS` that exist).
    Figures of the generated names (`FIGURE_PREFIXES`) that are not generated any more are removed.
    """
    results_csv, out_dir = Path(results_csv), Path(out_dir)
    df = read_results(results_csv)
    records = read_records(df, results_csv)
    vp_path = Path(viewpoints_csv) if viewpoints_csv else results_csv.parent / "viewpoints.csv"
    vp = read_viewpoints(vp_path) if vp_path.exists() else None
    submissions = results_csv.parent / SUBMISSIONS
    grid_rows = grid_results(results_csv, grids)
    parts, written = ["# Leaderboard", LEGEND], []
    for profile in reversed(PROFILES):
        rows = df[df.profile == profile]
        if rows.empty:
            continue
        figures = [f"figures/result_proportion_{profile}.png"]
        proportion_figure(main_rows(rows), profile, out_dir / figures[0])
        if looking_figure(main_rows(rows), records, profile, out_dir / f"figures/looking_{profile}.png"):
            figures.append(f"figures/looking_{profile}.png")
        for task in TASKS if vp is not None else ():
            task_vp = vp[(vp.profile == profile) & (vp.task == task)]
            if not task_vp.empty:
                figures.append(f"figures/viewpoints_{profile}_{task}.png")
                viewpoint_figure(task_vp, task, profile, out_dir / figures[-1])
        parts += profile_section(rows, profile, figures, records, submissions if submissions.is_dir() else None,
                                 grid_rows)
        written += figures
    points = compute_points(df, records)
    if not points.empty:
        written.append("figures/compute.png")
        compute_figure(points, out_dir / written[-1])
        parts.append(compute_section(points, written[-1]))
    keep = {Path(f).name for f in written} | {Path(f).with_suffix(".csv").name for f in written}
    for stale in sorted((out_dir / "figures").glob("*")) if (out_dir / "figures").is_dir() else ():
        if stale.name.startswith(FIGURE_PREFIXES) and stale.suffix in (".png", ".csv") and stale.name not in keep:
            stale.unlink()
    if (submissions := submissions_section(df, results_csv)) is not None:
        parts.append(submissions)
    md = out_dir / "LEADERBOARD.md"
    atomic_write_text(md, "\n\n".join(parts) + "\n")
    return md


def check(results_csv: str | Path, out_dir: str | Path, viewpoints_csv: str | Path | None = None,
          grids: Sequence[str | Path] | None = None) -> list[str]:
    """Where `out_dir`'s LEADERBOARD.md and figures differ from a fresh `render` of the data; empty when nowhere.

    The markdown and the figure data must match exactly, each PNG within `FIGURE_TOLERANCE`.
    """
    from matplotlib.testing.compare import compare_images
    out_dir, problems = Path(out_dir), []
    with tempfile.TemporaryDirectory() as tmp:
        fresh = render(results_csv, tmp, viewpoints_csv, grids).read_text().splitlines()
        md = out_dir / "LEADERBOARD.md"
        committed = md.read_text().splitlines() if md.exists() else []
        diff = next((i for i, (a, b) in enumerate(zip(committed, fresh)) if a != b), min(len(committed), len(fresh)))
        if committed != fresh:
            problems.append(f"{md}: line {diff + 1} differs from the data's: "
                            f"{(committed + [''])[diff]!r} (committed) vs {(fresh + [''])[diff]!r} (generated)")

        def names(folder: Path) -> set[str]:
            return {p.name for p in folder.glob("*") if p.name.startswith(FIGURE_PREFIXES)
                    and p.suffix in (".png", ".csv") and "-failed-diff" not in p.name} if folder.is_dir() else set()
        new, old = names(Path(tmp) / "figures"), names(out_dir / "figures")
        problems += [f"{out_dir / 'figures' / n}: generated from the data but not committed" for n in sorted(new - old)]
        problems += [f"{out_dir / 'figures' / n}: committed but not generated from the data" for n in sorted(old - new)]
        for name in sorted(new & old):
            ours, theirs = Path(tmp) / "figures" / name, out_dir / "figures" / name
            if name.endswith(".csv"):
                if ours.read_bytes() != theirs.read_bytes():
                    problems.append(f"{theirs}: its data differs from the data's")
                continue
            try:
                failed = compare_images(str(theirs), str(ours), tol=FIGURE_TOLERANCE)
            except Exception as e:  # sizes differ, or not a PNG
                failed = str(e)
            if failed:
                problems.append(f"{theirs}: differs from its regeneration ({failed.splitlines()[0]})")
    return problems
