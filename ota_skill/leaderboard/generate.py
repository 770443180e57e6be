"""`render` writes `LEADERBOARD.md` and its figures from the CSVs and records, deterministically (no dates, fixed
order, fixed PNG metadata); `check` compares what is committed with a fresh `render`."""
import tempfile
from pathlib import Path

from ota_skill.leaderboard.figures import (
    FIGURE_PREFIXES,
    FIGURE_TOLERANCE,
    looking_figure,
    proportion_figure,
    viewpoint_figure,
)
from ota_skill.leaderboard.schema import PROFILES
from ota_skill.leaderboard.store import read_records, read_results, read_viewpoints
from ota_skill.leaderboard.submission_info import submissions_section
from ota_skill.leaderboard.tables import LEGEND, profile_section
from ota_skill.names import TASKS
from ota_skill.utils.files import atomic_write_text


def render(results_csv: str | Path, out_dir: str | Path, viewpoints_csv: str | Path | None = None) -> Path:
    """Write `LEADERBOARD.md` and `figures/` under `out_dir` from the CSVs and records; returns the markdown path.

    `viewpoints_csv` defaults to `viewpoints.csv` beside `results_csv` and may be absent; so may the records.
    Figures of the generated names (`FIGURE_PREFIXES`) that are not generated any more are removed.
    """
    results_csv, out_dir = Path(results_csv), Path(out_dir)
    df = read_results(results_csv)
    records = read_records(df, results_csv)
    vp_path = Path(viewpoints_csv) if viewpoints_csv else results_csv.parent / "viewpoints.csv"
    vp = read_viewpoints(vp_path) if vp_path.exists() else None
    parts, written = ["# Leaderboard", LEGEND], []
    for profile in reversed(PROFILES):
        rows = df[df.profile == profile]
        if rows.empty:
            continue
        figures = [f"figures/result_proportion_{profile}.png"]
        proportion_figure(rows, profile, out_dir / figures[0])
        if looking_figure(rows, records, profile, out_dir / f"figures/looking_{profile}.png"):
            figures.append(f"figures/looking_{profile}.png")
        for task in TASKS if vp is not None else ():
            task_vp = vp[(vp.profile == profile) & (vp.task == task)]
            if not task_vp.empty:
                figures.append(f"figures/viewpoints_{profile}_{task}.png")
                viewpoint_figure(task_vp, task, profile, out_dir / figures[-1])
        parts += profile_section(rows, profile, figures, records)
        written += figures
    keep = {Path(f).name for f in written} | {Path(f).with_suffix(".csv").name for f in written}
    for stale in sorted((out_dir / "figures").glob("*")) if (out_dir / "figures").is_dir() else ():
        if stale.name.startswith(FIGURE_PREFIXES) and stale.suffix in (".png", ".csv") and stale.name not in keep:
            stale.unlink()
    if (submissions := submissions_section(df, results_csv)) is not None:
        parts.append(submissions)
    md = out_dir / "LEADERBOARD.md"
    atomic_write_text(md, "\n\n".join(parts) + "\n")
    return md


def check(results_csv: str | Path, out_dir: str | Path, viewpoints_csv: str | Path | None = None) -> list[str]:
    """Where `out_dir`'s LEADERBOARD.md and figures differ from a fresh `render` of the data; empty when nowhere.

    The markdown and the figure data must match exactly, each PNG within `FIGURE_TOLERANCE`.
    """
    from matplotlib.testing.compare import compare_images
    out_dir, problems = Path(out_dir), []
    with tempfile.TemporaryDirectory() as tmp:
        fresh = render(results_csv, tmp, viewpoints_csv).read_text().splitlines()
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
