"""How the tables and figures name and print things: method labels, marks, the order of runs, number formats."""
import math
from collections.abc import Iterable

import pandas as pd

from ota_skill.names import paper_name

SUBMISSION_MARK = "†"
"""Suffix of a community submission's name in the tables."""

SHORT_MARK = "‡"
"""Suffix of a cell with fewer episodes or seeds than its profile's protocol, and of an average over such cells
or over fewer tasks than its table; such rows are not ranked."""


def markdown_table(df: pd.DataFrame) -> str:
    """A GitHub markdown table of a frame's string cells (no `tabulate` dependency)."""
    def line(cells: Iterable[object]) -> str:
        return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"
    rows = (line(r) for r in df.itertuples(index=False))
    return "\n".join([line(df.columns), line("---" for _ in df.columns), *rows])


def method_label(method: str, submission: bool) -> str:
    """Display name of a row's method."""
    return paper_name.get(method, method) + (f" {SUBMISSION_MARK}" if submission else "")


def present_runs(df: pd.DataFrame, methods: Iterable[str], with_submissions: bool) -> list[tuple[str, bool]]:
    """(method, submission) pairs present in `df`: `methods` in order, then submissions by name."""
    own = [(m, False) for m in methods if ((df.method == m) & ~df.submission).any()]
    subs = sorted({(m, True) for m in df.loc[df.submission, "method"]}) if with_submissions else []
    return own + subs


def pm(mean: float, std: float, digits: int = 2) -> str:
    """`mean ± std`, or N/A for a missing value."""
    if mean is None or (isinstance(mean, float) and math.isnan(mean)):
        return "N/A"
    return f"{mean:.{digits}f} ± {std:.{digits}f}"


def pct_pair(pair: tuple[float, float] | None) -> str:
    """`avg% / max%` as Table III prints ASSIG and AIIG, or N/A."""
    if pair is None or any(math.isnan(x) for x in pair):
        return "N/A"
    return f"{100 * pair[0]:.1f}% / {100 * pair[1]:.1f}%"


def estimate(mean: float, interval: tuple[float, float] | None, spread: float | None, digits: int) -> str:
    """`mean [low, high]`, `mean ± spread` without an interval, `mean` without either, or N/A."""
    if math.isnan(mean):
        return "N/A"
    if interval is not None:
        return f"{mean:.{digits}f} [{interval[0]:.{digits}f}, {interval[1]:.{digits}f}]"
    return f"{mean:.{digits}f} ± {spread:.{digits}f}" if spread is not None else f"{mean:.{digits}f}"
