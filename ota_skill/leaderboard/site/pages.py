"""The site's pages as data for the templates: each a title and chapters (one per profile where it has several), each
chapter the sections of its markdown (`markup.sections`), its tables' rows tied to the runs they name."""
from __future__ import annotations

from dataclasses import dataclass, field

from ota_skill.leaderboard.site.markup import Section, Table, sections
from ota_skill.leaderboard.site.runs import Run


@dataclass(frozen=True)
class Video:
    """A recorded episode: its file under the site's root and what it shows."""

    src: str
    caption: str


@dataclass(frozen=True)
class Chapter:
    """One profile's part of a page (`profile` empty: a part no profile owns)."""

    profile: str
    sections: tuple[Section, ...]
    videos: tuple[Video, ...] = ()


@dataclass(frozen=True)
class Page:
    """A page of the site: its file (relative to the root), title, chapters; `board`: it carries the filters."""

    path: str
    title: str
    chapters: tuple[Chapter, ...]
    board: bool = False
    tables: list[Table] = field(default_factory=list, compare=False)
    """Every table of the page, in order (each numbered by `page`)."""


def chapter(markdown: str, labels: dict[str, Run], profile: str = "", videos: tuple[Video, ...] = ()) -> Chapter:
    """A chapter of `markdown`, each table row that names a run (its label column) marked with that run."""
    parts = tuple(sections(markdown))
    for part in parts:
        for piece in part.pieces:
            for group in piece.table.groups if piece.table else ():
                if (run := labels.get(group.label)) is not None:
                    group.kind, group.submission, group.href = run.kind, run.submission, run.page
    return Chapter(profile, parts, videos)


def page(path: str, title: str, chapters: list[Chapter], board: bool = False) -> Page:
    """A page of `chapters`, its tables numbered in order (`t1`, `t2`, ...: what the URL's sort state names)."""
    out = Page(path, title, tuple(chapters), board)
    for c in out.chapters:
        for s in c.sections:
            out.tables.extend(p.table for p in s.pieces if p.table is not None)
    for i, table in enumerate(out.tables, 1):
        table.key = f"t{i}"
    return out
