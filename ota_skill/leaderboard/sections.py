"""One profile's part of `LEADERBOARD.md`: Tables I-III and what looking costs in their blocks, the probability of
improvement, the grids of more seeds of that profile, the export notes, the ablation and demo tables, the figures."""
from __future__ import annotations

from pathlib import Path

import pandas as pd

from ota_skill.evaluation.metrics import EpisodeRecord
from ota_skill.leaderboard.blocks import Entry, declared, entries
from ota_skill.leaderboard.comparisons import grid_section, improvement_section
from ota_skill.leaderboard.compute import main_rows
from ota_skill.leaderboard.exports import comparison
from ota_skill.leaderboard.tables import (
    TABLE_II,
    Blocks,
    blocked,
    figure_links,
    info_tables,
    looking_tables,
    settings_line,
    table_blocks,
    task_tables,
    variant_sections,
)
from ota_skill.names import KNOWN_METHODS, METHODS


def export_notes(df: pd.DataFrame, ents: list[Entry], blocks: Blocks, records: dict[str, list[EpisodeRecord]],
                 submissions: Path | None) -> dict[str, list[str]]:
    """Per block, a line for each exported run it shows against the row of the run it names."""
    notes: dict[str, list[str]] = {}
    for e in ents:
        run = declared(submissions, e.method).run if e.submission else None
        if run is not None:
            notes.setdefault(blocks[(e.method, e.submission)], []).append(comparison(e, run, df, records))
    return notes


def profile_section(df: pd.DataFrame, profile: str, figures: list[str], records: dict[str, list[EpisodeRecord]],
                    submissions: Path | None = None,
                    grids: list[tuple[str, Path, pd.DataFrame, dict]] = ()) -> list[str]:
    """The markdown of one profile (`df`: its rows, checkpoints included); `grids`: (title, file, rows, records) of
    grids of more seeds, shown where they have rows of this profile."""
    everything = df
    df = main_rows(df)
    main = df[df.method.isin(METHODS) | df.submission]
    parts = [f"## Profile `{profile}`", settings_line(df)]
    if not main.empty:
        ents = entries(main, submissions)
        blocks = table_blocks(main, ents, records)
        sr, aggregates = task_tables(main, ents, blocks, "sr", records)
        parts.append(f"### Table I: success rate ↑\n\n"
                     f"{blocked(sr, profile, export_notes(everything, ents, blocks, records, submissions))}")
        if (poi := improvement_section(ents, blocks, aggregates)) is not None:
            parts.append(poi)
        for title, source, rows, grid_records in grids:
            if (rows.profile == profile).any():
                parts.append(grid_section(title, source, rows, grid_records, profile))
        el, _ = task_tables(main, ents, blocks, "el", records)
        parts += [f"### {TABLE_II}\n\n{blocked(el, profile)}",
                  f"### Table III: information gain and interaction\n\n"
                  f"{blocked(info_tables(main, ents, blocks, records), profile)}"]
    every = entries(df, submissions, KNOWN_METHODS)
    looking = looking_tables(df, every, table_blocks(df, every, records), records)
    parts.append("### What looking costs\n\n" + (blocked(looking, profile) if looking else
                 "No row of this profile carries these columns yet (rows of results schemas 1-2); `python -m "
                 "ota_skill.bench` re-evaluates them, without retraining, as their evaluation code changed."))
    parts += variant_sections(df)
    parts += figure_links(figures)
    return [p for p in parts if p]
