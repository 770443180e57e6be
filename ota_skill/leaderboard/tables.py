"""The markdown of `LEADERBOARD.md`: Tables I-III and what looking costs, each split in blocks (`blocks`), the
ablation and demo tables, each measured row beside the paper's (`paper.PAPER`)."""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ota_skill.evaluation.metrics import EpisodeRecord
from ota_skill.leaderboard.aggregates import UNRANKED, Aggregate, aggregate, interval_ranks
from ota_skill.leaderboard.blocks import (
    BLOCK_TITLES,
    PARTIAL,
    PRIVILEGED,
    RANKED,
    Entry,
    block_budget,
    block_of,
    entries,
    paper_budget,
)
from ota_skill.leaderboard.display import markdown_table, method_label, pct_pair, pm
from ota_skill.leaderboard.paper import PAPER
from ota_skill.leaderboard.task_means import (
    average,
    cell_text,
    complete,
    counts,
    interval_name,
    method_cells,
    tasks_text,
)
from ota_skill.names import ABLATION_COMPONENTS, ABLATIONS, DEMO_VARIANTS, KNOWN_METHODS, TASK_TITLES, TASKS
from ota_skill.protocol import MAX_STEPS
from ota_skill.training import profiles

_SUMMARY_DIGITS = {"sr": 2, "ef": 2, "to": 2, "el": 2, "fi": 2, "ni": 2, "aiig": 3, "assig": 3}
"""Columns of the ablation and demo tables, in the paper's order, with the paper's precision."""
Blocks = dict[tuple[str, bool], str]
"""(method, submission) -> its block (`blocks.RANKED`, `PRIVILEGED`, `PARTIAL`)."""


@dataclass(frozen=True)
class BlockTable:
    """One block of a table: its markdown and the entries it shows (whose budgets its budget line covers)."""

    markdown: str
    shown: tuple[Entry, ...]


def settings_line(df: pd.DataFrame) -> str:
    """What the rows' profiles change against the released settings (`profiles.describe`)."""
    changes = "; ".join(f"`{p}`: {profiles.describe(p)}" for p in sorted(df.profile.unique()) if p in profiles.PROFILES)
    return f"Settings against the released ones: {changes}" if changes else ""


def _budget(df: pd.DataFrame) -> str:
    """The budget line of the rows of a table without a Budget column (the ablation and demo tables): each field's
    values, with the profile's settings."""
    ents = entries(df, None, KNOWN_METHODS)
    return f"{block_budget([e.budget for e in ents], df.profile.iloc[0], None)}\n\n{settings_line(df)}"


def table_blocks(df: pd.DataFrame, ents: list[Entry], records: dict[str, list[EpisodeRecord]]) -> Blocks:
    """Each entry's block: privileged, ranked (every task of the table at the protocol, by its SR cells), partial."""
    tasks = [t for t in TASKS if t in set(df.task)]
    return {(e.method, e.submission): block_of(e, complete(method_cells(df, e.method, e.submission, "sr", records),
                                                           tasks)) for e in ents}


def blocked(tables: dict[str, BlockTable], profile: str, notes: dict[str, list[str]] | None = None) -> str:
    """A table's blocks in order, each under its heading and the budget line of the entries it shows, with notes."""
    parts = []
    for block in (RANKED, PRIVILEGED, PARTIAL):
        if block in tables:
            table = tables[block]
            parts.append(f"#### {BLOCK_TITLES[block]}\n\n{block_budget([e.budget for e in table.shown], profile)}"
                         f"\n\n{table.markdown}")
            parts += [f"- {n}" for n in (notes or {}).get(block, [])]
    return "\n\n".join(parts)


def _paper_average(paper: dict, tasks: list[str]) -> str:
    """The paper's "On Average": its 8-task mean ± std, or its mean over the table's tasks where it has fewer."""
    if len(tasks) == len(TASKS):
        return pm(*paper["avg"])
    return f"{sum(paper[t][0] for t in tasks) / len(tasks):.2f} (these {len(tasks)} tasks)"


def rank_order(ranks: list[str], means: list[float], higher_is_better: bool) -> list[int]:
    """Row indices by rank, then by mean (best first), the unranked last; ties keep their order."""
    def key(i: int) -> tuple:
        return (ranks[i] == UNRANKED, 0 if ranks[i] == UNRANKED else int(ranks[i]),
                -means[i] if higher_is_better else means[i])
    return sorted(range(len(ranks)), key=key)


def task_tables(df: pd.DataFrame, ents: list[Entry], blocks: Blocks, metric: str,
                records: dict[str, list[EpisodeRecord]], scope: str = "") -> tuple[dict[str, BlockTable], dict]:
    """Table I/II layout per block (tasks as columns, On Average, IQM; the ranked block with its Rank first, sorted
    by it) and each entry's `Aggregate`. `scope` prefixes the names that seed the intervals."""
    tasks = [t for t in TASKS if t in set(df.task)]
    profile, higher = df.profile.iloc[0], metric == "sr"
    items: dict[str, list[tuple[Aggregate, list[str], list[str] | None, Entry]]] = {}
    aggregates = {}
    for e in ents:
        cells = method_cells(df, e.method, e.submission, metric, records)
        agg = aggregate(cells, scope + interval_name(e.method, e.submission, profile, metric, cells))
        aggregates[(e.method, e.submission)] = agg
        texts = [cell_text(cells[t], scope + interval_name(e.method, e.submission, profile, metric, [t]))
                 if t in cells else "–" for t in tasks]
        measured = [method_label(e.method, e.submission), e.observes, e.budget.text(), "measured", *texts,
                    f"{agg.mean_text()} {tasks_text(cells, tasks)}", agg.iqm_text()]
        paper = None
        if not e.submission and e.method in PAPER[metric]:
            reported = PAPER[metric][e.method]
            paper = ["", "", paper_budget(), "paper", *(pm(*reported[t]) for t in tasks),
                     _paper_average(reported, tasks), ""]
        items.setdefault(blocks[(e.method, e.submission)], []).append((agg, measured, paper, e))
    columns = ["Method", "Observes", "Budget", "Source", *(TASK_TITLES[t] for t in tasks), "On Average", "IQM"]
    out = {}
    for block, rows in items.items():
        ranks = interval_ranks([r[0].mean_interval for r in rows], higher) if block == RANKED else None
        order = range(len(rows)) if ranks is None else rank_order(ranks, [r[0].mean for r in rows], higher)
        lines = []
        for i in order:
            lead = [] if ranks is None else [ranks[i]]
            lines.append([*lead, *rows[i][1]])
            if rows[i][2] is not None:
                lines.append([*([""] * len(lead)), *rows[i][2]])
        out[block] = BlockTable(markdown_table(pd.DataFrame(lines, columns=(["Rank"] if ranks else []) + columns)),
                                tuple(rows[i][3] for i in order))
    return out, aggregates


def _split(ents: list[Entry], blocks: Blocks, build: Callable[[Entry], list[list[str]] | None],
           columns: list[str]) -> dict[str, BlockTable]:
    """Per block, the table of the entries' rows (`build`: measured and paper rows, None to leave the entry out)."""
    rows: dict[str, list[list[str]]] = {}
    shown: dict[str, list[Entry]] = {}
    for e in ents:
        built = build(e)
        if built:
            block = blocks[(e.method, e.submission)]
            rows.setdefault(block, []).extend(built)
            shown.setdefault(block, []).append(e)
    return {b: BlockTable(markdown_table(pd.DataFrame(r, columns=columns)), tuple(shown[b])) for b, r in rows.items()}


def info_tables(df: pd.DataFrame, ents: list[Entry], blocks: Blocks,
                records: dict[str, list[EpisodeRecord]]) -> dict[str, BlockTable]:
    """Table III per block: ASSIG and AIIG (avg / max over tasks' episodes), FI and NI (mean ± std over tasks)."""
    tasks = [t for t in TASKS if t in set(df.task)]

    def build(e: Entry) -> list[list[str]]:
        per_task = e.rows.groupby("task")[["assig", "aiig", "fi", "ni"]].mean()
        gains = [pct_pair((per_task[g].mean(), e.rows[f"{g}_max"].max())) for g in ("assig", "aiig")]
        out = [[method_label(e.method, e.submission), "measured",
                counts(method_cells(df, e.method, e.submission, "sr", records), tasks), *gains,
                *(pm(per_task[m].mean(), per_task[m].std(ddof=0)) for m in ("fi", "ni"))]]
        if not e.submission and e.method in PAPER["info"]:
            p = PAPER["info"][e.method]
            out.append(["", "paper", "", pct_pair(p["assig"]), pct_pair(p["aiig"]), pm(*p["fi"]), pm(*p["ni"])])
        return out

    return _split(ents, blocks, build, ["Method", "Source", "Episodes×seeds", "ASSIG (avg / max)", "AIIG (avg / max)",
                                        "First Interaction", "Non-interaction"])


def looking_tables(df: pd.DataFrame, ents: list[Entry], blocks: Blocks,
                   records: dict[str, list[EpisodeRecord]]) -> dict[str, BlockTable]:
    """What looking costs per block, per run over its tasks: camera travel, views, views per success, target
    visibility; only rows that measured them (not rows of results schemas 1-2 until re-evaluated)."""
    tasks = [t for t in TASKS if t in set(df.task)]
    profile = df.profile.iloc[0]

    def build(e: Entry) -> list[list[str]] | None:
        rows = e.rows[e.rows.views.notna()]
        if rows.empty:
            return None
        texts = []
        for metric, digits in (("travel", 0), ("views", 2), ("visibility", 2)):
            measured = method_cells(rows, e.method, e.submission, metric, records)
            cells = {t: c for t, c in measured.items() if not math.isnan(c.mean)}
            texts.append(average(cells, interval_name(e.method, e.submission, profile, metric, cells), digits)[0]
                         if cells else "N/A")
        successes = float((rows.sr * rows.episodes).sum())
        per_success = f"{(rows.views * rows.episodes).sum() / successes:.1f}" if successes else "no success"
        return [[method_label(e.method, e.submission), texts[0], texts[1], per_success, texts[2],
                 counts(method_cells(rows, e.method, e.submission, "sr", records), tasks)]]

    return _split(ents, blocks, build, ["Method", "Camera travel (deg / episode)", "Views / episode",
                                        "Views per success", "Target visibility", "Episodes×seeds"])


def variant_table(df: pd.DataFrame, methods: list[str], paper: dict[str, dict],
                  flags: Callable[[str, pd.DataFrame | None], list[str]], flag_names: list[str]) -> str:
    """Ablation/demo layout: one row per variant with its setting columns, metrics averaged over tasks."""
    out = []
    for method in [m for m in methods if ((df.method == m) & ~df.submission).any()]:
        rows = df[(df.method == method) & ~df.submission]
        per_task = rows.groupby("task")[list(_SUMMARY_DIGITS)].mean()
        measured = [f"{per_task[m].mean():.{d}f}" for m, d in _SUMMARY_DIGITS.items()]
        out.append([method_label(method, False), "measured", *flags(method, rows), *measured])
        if method in paper:
            reported = [f"{paper[method][m]:.{d}f}" for m, d in _SUMMARY_DIGITS.items()]
            out.append(["", "paper", *flags(method, None), *reported])
    columns = ["Method", "Source", *flag_names, *(m.upper() for m in _SUMMARY_DIGITS)]
    return markdown_table(pd.DataFrame(out, columns=columns).replace("nan", "N/A"))


def ablation_flags(method: str, rows: pd.DataFrame | None) -> list[str]:
    """✓/✗ per ablation component of an OTA variant."""
    return ["✓" if on else "✗" for on in ABLATIONS.get(method, (True,) * len(ABLATION_COMPONENTS))]


def demo_flags(method: str, rows: pd.DataFrame | None) -> list[str]:
    """Demo count: what the measured rows used, or the paper's for its row."""
    if rows is None:
        return [str(DEMO_VARIANTS[method])]
    return ["/".join(str(d) for d in sorted(rows.demos.unique()))]


def variant_sections(df: pd.DataFrame) -> list[str]:
    """The ablation and demo-count tables of a profile's own rows, where variants of Ours have rows."""
    own, parts = df[~df.submission], []
    for title, methods, paper, flags, flag_names in (
            ("Ablation: voxel alignment, demo augmentation, auxiliary rewards", [*ABLATIONS, "ours"],
             PAPER["ablation"], ablation_flags, list(ABLATION_COMPONENTS)),
            ("Demo count", list(DEMO_VARIANTS), PAPER["demos"], demo_flags, ["demos"])):
        variants = own[own.method.isin(methods)]
        if (variants.method != "ours").any():
            parts.append(f"### {title}\n\n{_budget(variants)}\n\n"
                         f"{variant_table(variants, methods, paper, flags, flag_names)}")
    return parts


def figure_links(figures: list[str]) -> list[str]:
    """Markdown image links of the figures."""
    return [f"![{Path(f).stem}]({f})" for f in figures]


TABLE_II = f"Table II: episode length ↓ (a failure counts {MAX_STEPS})"
"""The heading of Table II."""
