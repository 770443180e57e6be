"""Comparisons between the ranked runs of a table: the probability of improvement of each over the others (Ours
against every fixed camera first), and a grid of more seeds on fewer tasks (`benchmarks/results/four_seeds.csv`)
as a block of its own."""
from __future__ import annotations

from pathlib import Path

import pandas as pd

from ota_skill.evaluation.metrics import EpisodeRecord
from ota_skill.leaderboard.aggregates import Aggregate, improvement
from ota_skill.leaderboard.blocks import RANKED, Entry, entries, method_camera_set
from ota_skill.leaderboard.display import markdown_table, method_label
from ota_skill.leaderboard.tables import Blocks, blocked, table_blocks, task_tables
from ota_skill.names import METHODS

OURS = "ours"
"""The method the fixed cameras are compared with."""
FIXED = tuple(m for m in METHODS if method_camera_set(m) not in ("active", "all"))
"""The fixed-camera methods (C2F on one camera set each; the oracle's fused views are not one camera)."""


def _label(e: Entry) -> str:
    return method_label(e.method, e.submission)


def ours_table(ranked: list[Entry], aggregates: dict) -> str | None:
    """P(Ours > each fixed camera) with its interval and what it says, or None without Ours or any fixed camera."""
    ours = next((e for e in ranked if e.method == OURS and not e.submission), None)
    fixed = [e for e in ranked if e.method in FIXED and not e.submission]
    if ours is None or not fixed:
        return None
    rows = []
    for e in fixed:
        imp = improvement(aggregates[(ours.method, False)], aggregates[(e.method, False)])
        rows.append([_label(e), imp.text(), str(imp.tasks), imp.verdict])
    return markdown_table(pd.DataFrame(rows, columns=["Ours (active) over", "P(Ours > it)", "tasks",
                                                      "Ours is"]))


def matrix_table(ranked: list[Entry], aggregates: dict) -> str:
    """P(row > column) for every pair of ranked runs, on the tasks both have."""
    rows = []
    for x in ranked:
        cells = []
        for y in ranked:
            imp = None if x is y else improvement(aggregates[(x.method, x.submission)],
                                                  aggregates[(y.method, y.submission)])
            cells.append("–" if imp is None else imp.text())
        rows.append([_label(x), *cells])
    return markdown_table(pd.DataFrame(rows, columns=["P(row > column)", *(_label(y) for y in ranked)]))


def improvement_section(ents: list[Entry], blocks: Blocks, aggregates: dict[tuple[str, bool], Aggregate],
                        heading: str = "###") -> str | None:
    """The probability-of-improvement tables of a table's ranked runs (SR), or None with fewer than two."""
    ranked = [e for e in ents if blocks[(e.method, e.submission)] == RANKED]
    if len(ranked) < 2:
        return None
    parts = [f"{heading} Probability of improvement (SR)",
             "Of the ranked runs, on the tasks both have: P(a run of X > a run of Y), ties one half, with its 95% "
             "stratified bootstrap interval; \"better\" where it lies wholly above 0.50."]
    if (ours := ours_table(ranked, aggregates)) is not None:
        parts.append(ours)
    parts.append(matrix_table(ranked, aggregates))
    return "\n\n".join(parts)


def grid_section(title: str, source: Path, df: pd.DataFrame, records: dict[str, list[EpisodeRecord]],
                 profile: str) -> str:
    """A grid of its own (more seeds on fewer tasks) as Table I's layout with its blocks, ranks and the probability
    of improvement, under `title`; `source` names its file."""
    own = df[~df.submission & df.method.isin(METHODS) & (df.profile == profile)]
    ents = entries(own, None)
    blocks = table_blocks(own, ents, records)
    tables, aggregates = task_tables(own, ents, blocks, "sr", records, scope=f"{source.name}/")
    parts = [f"### {title}", f"From `{source.as_posix()}` (its rows and episodes, not in `results.csv`); success rate, "
             "as Table I.", blocked(tables, profile)]
    if (poi := improvement_section(ents, blocks, aggregates, heading="####")) is not None:
        parts.append(poi)
    return "\n\n".join(parts)
