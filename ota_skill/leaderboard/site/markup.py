"""The leaderboard's markdown as HTML pieces: prose through markdown-it, tables parsed back into cells (so the site
can sort, filter and link their rows), a table's blocks split at their headings (`blocks.BLOCK_TITLES`).

The markdown is the one `LEADERBOARD.md` is made of (`tables.py` and its neighbours write it); nothing here computes
a number, it only gives each cell a sort value and each row the run it belongs to.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

from markdown_it import MarkdownIt

from ota_skill.leaderboard.blocks import BLOCK_TITLES

_MD = MarkdownIt("commonmark", {"html": False, "typographer": False}).enable("table")
"""The markdown renderer: CommonMark with GFM tables, raw HTML escaped."""
_NUMBER = re.compile(r"-?\d+(?:\.\d+)?")
"""The first number of a cell is its sort value (`0.50 [0.20, 0.80] (10×1)` sorts as 0.50)."""
_UNESCAPED_PIPE = re.compile(r"(?<!\\)\|")
"""Cell separators of a `display.markdown_table` line (a `|` inside a cell is written `\\|`)."""
LABEL_COLUMNS = ("Method", "Submission")
"""The columns that name a row's run; a table without one is labelled by its first column."""
_BLOCK_HEADINGS = {f"#### {title}": block for block, title in BLOCK_TITLES.items()}
"""A block's heading line -> its block."""


def html(markdown: str) -> str:
    """Markdown (paragraphs, lists, headings, links, images, code, tables) as HTML."""
    return _MD.render(markdown)


def inline(markdown: str) -> str:
    """One line of markdown (a table cell) as inline HTML."""
    return _MD.renderInline(markdown)


def sort_value(text: str) -> float | None:
    """A cell's sort value: its first number, or None (`–`, `N/A`, words)."""
    match = _NUMBER.search(text.replace("−", "-"))
    return float(match.group()) if match else None


@dataclass(frozen=True)
class Row:
    """One table row: its cells (markdown) and their sort values."""

    cells: tuple[str, ...]

    @property
    def values(self) -> tuple[float | None, ...]:
        """Each cell's sort value."""
        return tuple(sort_value(c) for c in self.cells)


@dataclass
class Group:
    """A row with the rows that continue it (the paper's row under a measured one: its Method cell is empty);
    sorting moves a group whole."""

    rows: list[Row]
    label: str
    """The Method cell of its first row (a `display.method_label`), or its first cell where there is none."""
    kind: str = ""
    """What the run observes (`site.runs.KINDS`), where the label names a run."""
    submission: bool = False
    href: str = ""
    """The run's page, where the label names a run."""


@dataclass
class Table:
    """A `display.markdown_table` parsed back: the header and the groups of rows."""

    columns: tuple[str, ...]
    groups: list[Group] = field(default_factory=list)
    key: str = ""
    """Its name on its page (`pages.page` numbers them), which the URL's sort state uses."""

    @property
    def label_column(self) -> int:
        """The index of the column that names a row's run (`LABEL_COLUMNS`, else the first)."""
        return next((self.columns.index(c) for c in LABEL_COLUMNS if c in self.columns), 0)


def _cells(line: str) -> tuple[str, ...]:
    """The cells of one table line, unescaped."""
    inner = line.strip().removeprefix("|").removesuffix("|")
    return tuple(c.strip().replace("\\|", "|") for c in _UNESCAPED_PIPE.split(inner))


def parse_table(lines: list[str]) -> Table:
    """A markdown table (header, `---` line, rows) as a `Table`; ValueError where a row has another width."""
    columns, rows = _cells(lines[0]), [Row(_cells(line)) for line in lines[2:]]
    table = Table(columns)
    lead = table.label_column
    for row in rows:
        if len(row.cells) != len(columns):
            raise ValueError(f"a table row has {len(row.cells)} cells, its header {len(columns)}: {row.cells}")
        if row.cells[lead] or not table.groups:
            table.groups.append(Group([row], row.cells[lead]))
        else:
            table.groups[-1].rows.append(row)
    return table


@dataclass(frozen=True)
class Piece:
    """A run of prose (`html`) or a table (`table`) of one markdown text, in order."""

    html: str = ""
    table: Table | None = None


def pieces(markdown: str) -> list[Piece]:
    """A markdown text split into prose and tables (a table: consecutive lines starting with `|`)."""
    out: list[Piece] = []
    prose: list[str] = []
    table: list[str] = []
    for line in [*markdown.splitlines(), ""]:
        if line.startswith("|"):
            table.append(line)
            continue
        if table:
            if "".join(prose).strip():
                out.append(Piece(html=html("\n".join(prose))))
            out.append(Piece(table=parse_table(table)))
            prose, table = [], []
        prose.append(line)
    if "".join(prose).strip():
        out.append(Piece(html=html("\n".join(prose))))
    return out


@dataclass(frozen=True)
class Section:
    """A part of a markdown text: before any block heading (`block` empty), or one block of a table."""

    block: str
    title: str
    pieces: tuple[Piece, ...]


def sections(markdown: str) -> list[Section]:
    """A markdown text split at its block headings (`#### <BLOCK_TITLES[block]>`), each part in pieces; a block
    runs to the next heading of any kind."""
    out, block, lines = [], "", []
    for line in [*markdown.splitlines(), None]:
        starts = line is None or line in _BLOCK_HEADINGS or (block and line.startswith("#"))
        if starts:
            if "\n".join(lines).strip():
                out.append(Section(block, BLOCK_TITLES.get(block, ""), tuple(pieces("\n".join(lines)))))
            block, lines = _BLOCK_HEADINGS.get(line, ""), []
            if line is None or line in _BLOCK_HEADINGS:
                continue
        lines.append(line)
    return out
