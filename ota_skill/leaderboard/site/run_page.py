"""The markdown of one run's page, per profile: what it observes and its budget (`blocks.entries`), its task cells
as Tables I and II print them, how its episodes ended and what the executor did at each act step, the rows behind it
(code versions, run ids, records), its viewpoint figures; for a submission, its manifest and whether its seeds were
public or hidden."""
from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import pandas as pd

from ota_skill.evaluation import episodes
from ota_skill.evaluation.metrics import ENDS, EXECUTOR_STATUSES, EpisodeRecord
from ota_skill.leaderboard.blocks import HIDDEN_SUFFIX, Entry, entries
from ota_skill.leaderboard.compute import main_rows
from ota_skill.leaderboard.display import markdown_table
from ota_skill.leaderboard.site.markup import Table
from ota_skill.leaderboard.site.runs import KINDS, Run
from ota_skill.leaderboard.submission_info import MISSING
from ota_skill.names import KNOWN_METHODS, TASK_TITLES, TASKS
from ota_skill.submissions.manifest import MANIFEST, METADATA, OPTIONAL, REQUIRED

_RATES = {"success": "sr", "timeout": "to", "execution_failure": "ef"}
"""Each end (`metrics.ENDS`) and the results column of its rate."""
RUN_COLUMNS = ("task", "seed", "updates", "episodes", "run_id", "code_version", "git_commit", "date", "device")
"""The columns of a run's rows that its page lists (`schema.RESULTS_SCHEMA`)."""


def measured_cells(tables: list[Table], labels: tuple[str, ...]) -> dict[str, str]:
    """Column -> cell of the measured row of `labels` in `tables` (a part of a profile's markdown), or empty."""
    for table in tables:
        for group in table.groups:
            if group.label in labels:
                return dict(zip(table.columns, group.rows[0].cells))
    return {}


def _ends(rows: pd.DataFrame) -> dict[str, tuple[int, int]]:
    """End -> (episodes that ended so, episodes) over a task's rows: each row's rate times its episodes."""
    n = int(rows.episodes.sum())
    return {end: (int(round((rows[col] * rows.episodes).sum())), n) for end, col in _RATES.items()}


def _statuses(rows: pd.DataFrame, records: dict[str, list[EpisodeRecord]]) -> str:
    """Shares of the act steps of a task's episodes by executor status, from the records (or why not)."""
    if not all(r in records for r in rows.run_id):
        return "no records"
    counted = Counter(s for r in rows.run_id for rec in records[r] for s in rec.statuses)
    total = sum(counted.values())
    return " · ".join(f"{s} {counted[s] / total:.0%}" for s in EXECUTOR_STATUSES if counted[s]) if total else "–"


def task_table(rows: pd.DataFrame, sr: dict[str, str], el: dict[str, str],
               records: dict[str, list[EpisodeRecord]]) -> str:
    """Per task: SR and EL as the tables print them, each end's share of the episodes, the act steps' statuses."""
    lines = []
    for task in [t for t in TASKS if t in set(rows.task)]:
        task_rows = rows[rows.task == task]
        ends = _ends(task_rows)
        lines.append([TASK_TITLES[task], sr.get(TASK_TITLES[task], MISSING), el.get(TASK_TITLES[task], MISSING),
                      *(f"{k}/{n} ({k / n:.0%})" for k, n in ends.values()), _statuses(task_rows, records)])
    columns = ["Task", "SR (Table I)", "EL (Table II)", *(e.replace("_", " ").capitalize() for e in ENDS),
               "Act steps by executor status"]
    return markdown_table(pd.DataFrame(lines, columns=columns))


def rows_table(rows: pd.DataFrame, results_csv: Path) -> str:
    """Every row of the run (checkpoints included): its key, versions and run id, and its records where written."""
    lines = []
    for r in rows.assign(order=rows.task.map(TASKS.index)).sort_values(["order", "seed", "updates"]).itertuples():
        path = episodes.records_path(results_csv, r.profile, r.run_id)
        cells = [TASK_TITLES[r.task] if c == "task" else str(getattr(r, c)) for c in RUN_COLUMNS]
        rel = path.relative_to(results_csv.parent).as_posix()
        lines.append([*cells, f"[{path.name}]({rel})" if path.exists() else "not written"])
    return markdown_table(pd.DataFrame(lines, columns=[*RUN_COLUMNS, "records"]))


def manifest_table(manifest: dict) -> str:
    """Every field a manifest may hold (`submissions.manifest`), in its order, with what this one says."""
    def cell(value) -> str:
        text = ", ".join(map(str, value)) if isinstance(value, list) else str(value)
        return text.replace("\n", " ") or MISSING
    fields = [*REQUIRED, *OPTIONAL, *METADATA]
    lines = [[f"`{f}`", cell(manifest[f]) if f in manifest else MISSING] for f in fields]
    return markdown_table(pd.DataFrame(lines, columns=["Field", "Value"]))


def seeds_line(run: Run, df: pd.DataFrame) -> str:
    """Whether a submission's rows were evaluated on the public seeds, the hidden ones, or both, per profile."""
    rows = run.rows(df)
    if rows.empty:
        return "Not evaluated yet: no rows in `results.csv`."
    sets = []
    for profile in sorted(rows.profile.unique()):
        names = set(rows[rows.profile == profile].method)
        kinds = [k for k, n in (("public", run.name), ("hidden", run.name + HIDDEN_SUFFIX)) if n in names]
        sets.append(f"`{profile}`: {' and '.join(kinds)} seeds")
    return ("Evaluation seeds: " + "; ".join(sets) + ". Public seeds are the protocol's (`ota_skill.protocol`), "
            "which anyone can rerun; hidden seeds come from a salt only the maintainers hold "
            "(`ota_skill.submissions.seeds`), so those rows cannot have been tuned to.")


def _entry(run: Run, rows: pd.DataFrame, submissions: Path | None) -> Entry | None:
    """The run's `Entry` among its profile's rows (what it observes, its budget), public rows first."""
    return next((e for e in entries(rows, submissions, KNOWN_METHODS) if e.method in (run.name,
                 run.name + HIDDEN_SUFFIX) and e.submission == run.submission), None)


def profile_part(run: Run, rows: pd.DataFrame, tables: dict[str, list[Table]], figures: list[str],
                 records: dict[str, list[EpisodeRecord]], submissions: Path | None, results_csv: Path) -> str:
    """The markdown of one profile of a run's page (`rows`: its rows of that profile; `tables`: the profile's
    Table I and II, "sr" and "el"; `figures`: its viewpoint figures)."""
    profile, main = rows.profile.iloc[0], main_rows(rows)
    entry = _entry(run, main, submissions)
    sr, el = measured_cells(tables["sr"], run.labels), measured_cells(tables["el"], run.labels)
    kind = "" if KINDS[run.kind] in entry.observes else f" ({KINDS[run.kind]})"
    parts = [f"## Profile `{profile}`",
             f"- Observes: {entry.observes}{kind}\n- Budget: {entry.budget.text()}\n"
             f"- In Table I: {'yes, with rank ' + sr['Rank'] if sr.get('Rank') else 'yes' if sr else 'no'}"
             f"{'' if sr else ' (an ablation or demo variant: its profile’s variant tables)'}",
             f"### Per task\n\n{task_table(main, sr, el, records)}",
             f"### Rows\n\nEach row of `results.csv` behind it, its checkpoints included, with the code version "
             f"(`ota_skill.versions`), the commit and the run id.\n\n{rows_table(rows, results_csv)}"]
    if figures:
        parts.append("### Viewpoints chosen\n\nEvery method's successful episodes on each task where this one has "
                     "viewpoints.\n\n" + "\n\n".join(f"![{Path(f).stem}]({f})" for f in figures))
    return "\n\n".join(parts)


def manifest_part(run: Run, df: pd.DataFrame, submissions: Path | None) -> str:
    """The markdown of a submission's manifest and its seeds."""
    path = submissions / run.name / MANIFEST if submissions else None
    manifest = json.loads(path.read_text()) if path is not None and path.is_file() else {}
    where = f"`submissions/{run.name}/{MANIFEST}`" if manifest else "no manifest (its folder is not there)"
    return (f"## Manifest\n\nWhat {where} says; {MISSING} where it says nothing.\n\n{manifest_table(manifest)}\n\n"
            f"{seeds_line(run, df)}")
