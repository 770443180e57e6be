"""The markdown of `LEADERBOARD.md`: Tables I-III, what looking costs, the ablation and demo tables, the legend,
each measured row beside the paper's (`paper.PAPER`)."""
import math
from collections.abc import Callable
from pathlib import Path

import pandas as pd

from ota_skill.evaluation.metrics import EpisodeRecord
from ota_skill.leaderboard.display import (
    SHORT_MARK,
    SUBMISSION_MARK,
    markdown_table,
    method_label,
    pct_pair,
    pm,
    present_runs,
)
from ota_skill.leaderboard.paper import PAPER
from ota_skill.leaderboard.schema import PROFILES
from ota_skill.leaderboard.task_means import (
    average,
    cell_text,
    competition_ranks,
    complete,
    counts,
    interval_name,
    method_cells,
    tasks_text,
)
from ota_skill.names import ABLATION_COMPONENTS, ABLATIONS, DEMO_VARIANTS, KNOWN_METHODS, METHODS, TASK_TITLES, TASKS
from ota_skill.protocol import MAX_STEPS
from ota_skill.training import profiles

_SUMMARY_DIGITS = {"sr": 2, "ef": 2, "to": 2, "el": 2, "fi": 2, "ni": 2, "aiig": 3, "assig": 3}
"""Columns of the ablation and demo tables, in the paper's order, with the paper's precision."""


def _budget(df: pd.DataFrame) -> str:
    """What a table's rows ran with: profile, updates, demos, seeds, episodes, device, submissions."""
    def values(col: str) -> str:
        return "/".join(str(v) for v in sorted(df[col].unique()))
    text = (f"profile `{values('profile')}` · updates {values('updates')} · demos {values('demos')} · "
            f"training seeds {values('seed')} · episodes {values('episodes')} per seed · device {values('device')}")
    if df.submission.any():
        text += f" · {SUBMISSION_MARK} community submission"
    changes = "; ".join(f"`{p}`: {profiles.describe(p)}" for p in sorted(df.profile.unique()) if p in profiles.PROFILES)
    return f"{text}\n\nSettings against the released ones: {changes}" if changes else text


def _task_table(df: pd.DataFrame, metric: str, records: dict[str, list[EpisodeRecord]]) -> str:
    """Table I/II layout: a measured row (and the paper's) per method, tasks as columns, On Average, Rank."""
    tasks = [t for t in TASKS if t in set(df.task)]
    profile = df.profile.iloc[0]
    out, averages = [], []
    for method, sub in present_runs(df, METHODS, with_submissions=True):
        cells = method_cells(df, method, sub, metric, records)
        texts = [cell_text(cells[t], interval_name(method, sub, profile, metric, [t])) if t in cells else "–"
                 for t in tasks]
        avg, mean = average(cells, interval_name(method, sub, profile, metric, cells))
        out.append([method_label(method, sub), "measured", *texts, f"{avg} {tasks_text(cells, tasks)}"])
        averages.append(mean if complete(cells, tasks) else None)
        if not sub and method in PAPER[metric]:
            paper = PAPER[metric][method]
            out.append(["", "paper", *(pm(*paper[t]) for t in tasks), pm(*paper["avg"])])
            averages.append("paper")
    measured = [a for a in averages if a != "paper"]
    ranks = iter(competition_ranks(measured, higher_is_better=metric == "sr"))
    for r, a in zip(out, averages):
        r.append("" if a == "paper" else next(ranks))
    return markdown_table(pd.DataFrame(out, columns=["Method", "Source", *(TASK_TITLES[t] for t in tasks),
                                                "On Average", "Rank"]))


def _info_table(df: pd.DataFrame, records: dict[str, list[EpisodeRecord]]) -> str:
    """Table III layout: ASSIG and AIIG (avg / max over tasks' episodes), FI and NI (mean ± std over tasks)."""
    tasks = [t for t in TASKS if t in set(df.task)]
    out = []
    for method, sub in present_runs(df, METHODS, with_submissions=True):
        rows = df[(df.method == method) & (df.submission == sub)]
        per_task = rows.groupby("task")[["assig", "aiig", "fi", "ni"]].mean()
        gains = [pct_pair((per_task[g].mean(), rows[f"{g}_max"].max())) for g in ("assig", "aiig")]
        out.append([method_label(method, sub), "measured", counts(method_cells(df, method, sub, "sr", records), tasks),
                    *gains, *(pm(per_task[m].mean(), per_task[m].std(ddof=0)) for m in ("fi", "ni"))])
        if not sub and method in PAPER["info"]:
            p = PAPER["info"][method]
            out.append(["", "paper", "", pct_pair(p["assig"]), pct_pair(p["aiig"]), pm(*p["fi"]), pm(*p["ni"])])
    return markdown_table(pd.DataFrame(out, columns=["Method", "Source", "Episodes×seeds", "ASSIG (avg / max)",
                                                "AIIG (avg / max)", "First Interaction", "Non-interaction"]))


def _looking_table(df: pd.DataFrame, records: dict[str, list[EpisodeRecord]]) -> str | None:
    """What looking costs, per method over its tasks: camera travel, views, views per success, target visibility.

    None when no row of `df` measured them (rows of schemas 1-2 until re-evaluated).
    """
    tasks = [t for t in TASKS if t in set(df.task)]
    profile = df.profile.iloc[0]
    out = []
    for method, sub in present_runs(df, KNOWN_METHODS, with_submissions=True):
        rows = df[(df.method == method) & (df.submission == sub) & df.views.notna()]
        if rows.empty:
            continue
        texts = []
        for metric, digits in (("travel", 0), ("views", 2), ("visibility", 2)):
            measured = method_cells(rows, method, sub, metric, records)
            cells = {t: c for t, c in measured.items() if not math.isnan(c.mean)}
            texts.append(average(cells, interval_name(method, sub, profile, metric, cells), digits)[0]
                         if cells else "N/A")
        successes = float((rows.sr * rows.episodes).sum())
        per_success = f"{(rows.views * rows.episodes).sum() / successes:.1f}" if successes else "no success"
        out.append([method_label(method, sub), texts[0], texts[1], per_success, texts[2],
                    counts(method_cells(rows, method, sub, "sr", records), tasks)])
    if not out:
        return None
    return markdown_table(pd.DataFrame(out, columns=["Method", "Camera travel (deg / episode)", "Views / episode",
                                                "Views per success", "Target visibility", "Episodes×seeds"]))


def _variant_table(df: pd.DataFrame, methods: list[str], paper: dict[str, dict],
                   flags: Callable[[str, pd.DataFrame | None], list[str]], flag_names: list[str]) -> str:
    """Ablation/demo layout: one row per variant with its setting columns, metrics averaged over tasks."""
    out = []
    for method, _ in present_runs(df, methods, with_submissions=False):
        rows = df[(df.method == method) & ~df.submission]
        per_task = rows.groupby("task")[list(_SUMMARY_DIGITS)].mean()
        measured = [f"{per_task[m].mean():.{d}f}" for m, d in _SUMMARY_DIGITS.items()]
        out.append([method_label(method, False), "measured", *flags(method, rows), *measured])
        if method in paper:
            reported = [f"{paper[method][m]:.{d}f}" for m, d in _SUMMARY_DIGITS.items()]
            out.append(["", "paper", *flags(method, None), *reported])
    columns = ["Method", "Source", *flag_names, *(m.upper() for m in _SUMMARY_DIGITS)]
    return markdown_table(pd.DataFrame(out, columns=columns).replace("nan", "N/A"))


def _ablation_flags(method: str, rows: pd.DataFrame | None) -> list[str]:
    """✓/✗ per ablation component of an OTA variant."""
    return ["✓" if on else "✗" for on in ABLATIONS.get(method, (True,) * len(ABLATION_COMPONENTS))]


def _demo_flags(method: str, rows: pd.DataFrame | None) -> list[str]:
    """Demo count: what the measured rows used, or the paper's for its row."""
    if rows is None:
        return [str(DEMO_VARIANTS[method])]
    return ["/".join(str(d) for d in sorted(rows.demos.unique()))]


def _protocols() -> str:
    """Each profile's protocol in words: `smoke` 2×1, ... (episodes × seeds)."""
    return ", ".join(f"`{p}` {profiles.PROFILES[p].episodes}×{profiles.PROFILES[p].seeds}" for p in PROFILES)


LEGEND = f"""Generated by `python -m ota_skill.leaderboard` from `results.csv`, `viewpoints.csv` and the per-episode
records in `episodes/`; do not edit by hand: `python -m ota_skill.leaderboard --check` (a CI step) fails where
this file or a figure differs from what the data gives.

- Task cells of Tables I and II: mean over seeds of each seed's metric (`ota_skill.evaluation.metrics`), its 95%
  bootstrap interval over episodes (and seeds, where there are several; `ota_skill.evaluation.intervals`), and
  (episodes×seeds). Rows without per-episode records (evaluated before they were written) get SR's interval from
  their count of successes, which is the interval the records would give, and EL's only where no episode succeeded;
  otherwise ± population std over seeds, or the bare mean for one seed. Where every episode ended alike the interval
  is a point (0 successes in 10 gives [0.00, 0.00]).
- {SHORT_MARK}: fewer episodes or seeds than the profile's protocol (episodes×seeds: {_protocols()}), or an average
  over fewer tasks than its table; such rows are not ranked.
- "On Average": mean over the per-task means of the tasks present in the row (the paper's convention), with its
  bootstrap interval stratified by task (± population std over tasks where a cell has no per-episode values).
  The paper's averages cover all 8 tasks, ± std over tasks. Rank: by the average as printed, among ranked rows.
- FI and NI of Table III: mean ± population std over the per-task means.
- ASSIG / AIIG (avg / max): mean over tasks / largest single-episode value; N/A where not measured.
- What looking costs: camera travel per episode (degrees of arc on the viewpoint sphere, from the reset view;
  N/A for fixed cameras), views per episode (one per act step), views per success (all views over all successes of
  the row's tasks) and the target's visibility (at each act step, the share of the pixels of the task object of
  the next demo waypoint that the view acted on shows; `ota_skill.evaluation.visibility`), averaged over tasks as above.
- Ablation and demo tables: means over the tasks present, as the paper prints them.
- "paper" rows: the paper's own numbers (`ota_skill.leaderboard.PAPER`). {SUBMISSION_MARK}: community submission.
"""


def profile_section(df: pd.DataFrame, profile: str, figures: list[str],
                     records: dict[str, list[EpisodeRecord]]) -> list[str]:
    """The markdown of one profile: Tables I-III, what looking costs, ablation and demo tables, figure links."""
    main = df[df.method.isin(METHODS) | df.submission]
    parts = [f"## Profile `{profile}`"]
    if not main.empty:
        parts += [f"### Table I: success rate ↑\n\n{_budget(main)}\n\n{_task_table(main, 'sr', records)}",
                  f"### Table II: episode length ↓ (a failure counts {MAX_STEPS})\n\n{_budget(main)}\n\n"
                  f"{_task_table(main, 'el', records)}",
                  f"### Table III: information gain and interaction\n\n{_budget(main)}\n\n{_info_table(main, records)}"]
    looking = _looking_table(df, records)
    parts.append("### What looking costs\n\n" + (f"{_budget(df)}\n\n{looking}" if looking else
                 "No row of this profile carries these columns yet (rows of results schemas 1-2); `python -m "
                 "ota_skill.bench` re-evaluates them, without retraining, as their evaluation code changed."))
    own = df[~df.submission]
    for title, methods, paper, flags, flag_names in (
            ("Ablation: voxel alignment, demo augmentation, auxiliary rewards", [*ABLATIONS, "ours"],
             PAPER["ablation"], _ablation_flags, list(ABLATION_COMPONENTS)),
            ("Demo count", list(DEMO_VARIANTS), PAPER["demos"], _demo_flags, ["demos"])):
        variants = own[own.method.isin(methods)]
        if (variants.method != "ours").any():
            table = _variant_table(variants, methods, paper, flags, flag_names)
            parts.append(f"### {title}\n\n{_budget(variants)}\n\n{table}")
    parts += [f"![{Path(f).stem}]({f})" for f in figures]
    return parts

