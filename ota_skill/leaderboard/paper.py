"""The numbers the paper reports (Wang et al., *Observe Then Act*), read from `paper_results.csv` in this package.

The file is tidy: one row per reported number, with the `table` it is printed in (`TABLES`), the `method`
(`names.METHODS` and the ablation / demo variants), the `task` (`names.TASKS`, or `avg` for the mean over the
8 tasks: the "On Average" column of Tables I-II and every number of Tables III-V), the `metric` (a
`results.csv` column), the `statistic` (`mean`, `std` over seeds or tasks, or `max` over episodes) and the
`value`. ASSIG and AIIG are fractions (Table III prints percentages); a number the paper prints as N/A has
no row. Checked against `paper/observe_then_act.tex`.
"""
from importlib import resources

import pandas as pd

from ota_skill.leaderboard.schema import LeaderboardError
from ota_skill.names import TASKS

PAPER_FILE = "paper_results.csv"
"""The data file, beside this module (the wheel carries it: pyproject's package-data)."""

TABLES: dict[str, tuple[str, str]] = {
    "Table I": ("sr", "tab:Average Success Rate"),
    "Table II": ("el", "tab: Average Episode Length"),
    "Table III": ("info", "tab:Information Gain"),
    "Table IV": ("ablation", "tab:ablation"),
    "Table V": ("demos", "tab:demo_quantities"),
}
"""The paper's tables with numbers: name -> (key of `PAPER`, `\\label` in the paper's source)."""

PAIRS: dict[str, tuple[str, str]] = {"assig": ("mean", "max"), "aiig": ("mean", "max"), "fi": ("mean", "std"),
                                     "ni": ("mean", "std"), "sr": ("mean", "std"), "el": ("mean", "std")}
"""The two statistics of each metric printed as a pair (Tables I-III), in print order."""

COLUMNS = ("table", "method", "task", "metric", "statistic", "value")
"""Header of `paper_results.csv`."""


def read_paper_results() -> pd.DataFrame:
    """The tidy table of the paper's numbers, checked: known tables, numeric values, one row per number."""
    with resources.files(__package__).joinpath(PAPER_FILE).open("r", encoding="utf-8") as f:
        df = pd.read_csv(f, dtype={c: str for c in COLUMNS[:-1]}, float_precision="round_trip")
    where = f"{__package__}/{PAPER_FILE}"
    if tuple(df.columns) != COLUMNS:
        raise LeaderboardError(f"{where}: header {list(df.columns)}, expected {list(COLUMNS)}")
    if unknown := sorted(set(df.table) - set(TABLES)):
        raise LeaderboardError(f"{where}: unknown table(s) {unknown}; the paper's are {list(TABLES)}")
    if df.value.dtype.kind != "f" or df.value.isna().any():
        raise LeaderboardError(f"{where}: a value is empty or not a number (N/A numbers have no row)")
    if (twice := df[df.duplicated(list(COLUMNS[:-1]))]).size:
        raise LeaderboardError(f"{where}: a number appears twice: {twice.iloc[0].to_dict()}")
    return df


def _pair(rows: pd.DataFrame, metric: str) -> tuple[float, float] | None:
    """The (first, second) statistics of `metric` in `PAIRS` order, or None where the paper prints N/A."""
    values = rows[rows.metric == metric].set_index("statistic").value
    return None if values.empty else tuple(float(values[s]) for s in PAIRS[metric])


def paper_numbers(df: pd.DataFrame) -> dict[str, dict]:
    """The tidy table as `PAPER`: table key -> method -> task -> (mean, std) for Tables I-II, method -> metric ->
    pair or None for Table III, method -> metric -> mean for Tables IV-V."""
    out: dict[str, dict] = {}
    for table, (key, _) in TABLES.items():
        rows = df[df.table == table]
        out[key] = {}
        for method in rows.method.unique():
            mine = rows[rows.method == method]
            if key in ("sr", "el"):
                out[key][method] = {t: _pair(mine[mine.task == t], key) for t in TASKS + ("avg",)}
            elif key == "info":
                out[key][method] = {m: _pair(mine, m) for m in ("assig", "aiig", "fi", "ni")}
            else:
                out[key][method] = {r.metric: float(r.value) for r in mine.itertuples()}
    return out


PAPER: dict[str, dict] = paper_numbers(read_paper_results())
"""The paper's reported numbers, keyed by table (`TABLES`), then method (names.METHODS and variants)."""
