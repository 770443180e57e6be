"""The locked store: `results.csv` and `viewpoints.csv` read and validated against their schemas, upserted
atomically under an advisory lock, and the per-episode records behind the rows read and checked.

Files are kept as text ("raw") so untouched rows are written back verbatim.
"""
import contextlib
import csv
import datetime
import fcntl
import math
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

import numpy as np
import pandas as pd

from ota_skill.evaluation import episodes
from ota_skill.evaluation.metrics import LOOKING, METRICS, EpisodeRecord, summarise
from ota_skill.leaderboard.schema import (
    RESULTS_KEY,
    RESULTS_LAYOUTS,
    RESULTS_SCHEMA,
    RUN_KEY,
    VIEWPOINTS_SCHEMA,
    VIEWPOINTS_UNIQUE,
    Column,
    LeaderboardError,
)
from ota_skill.names import KNOWN_METHODS
from ota_skill.utils.files import atomic_write, remove_stale_temps


def _read_raw(path: Path) -> pd.DataFrame:
    """The CSV as strings, or LeaderboardError if it is not a well-formed CSV (ragged rows included)."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            records = list(csv.reader(f, strict=True))
    except (csv.Error, UnicodeDecodeError) as e:
        raise LeaderboardError(f"{path}: not a readable CSV ({e}); fix or remove it") from None
    if not records:
        raise LeaderboardError(f"{path}: empty file (no header); fix or remove it")
    header = records[0]
    if len(set(header)) != len(header):
        raise LeaderboardError(f"{path}: repeated column name in the header")
    for i, r in enumerate(records[1:], start=1):
        if len(r) != len(header):
            raise LeaderboardError(f"{path}: row {i} has {len(r)} fields, the header {len(header)}; fix or remove it")
    return pd.DataFrame(records[1:], columns=header, dtype=str)


def _parse(raw: pd.DataFrame, schema: tuple[Column, ...], unique: tuple[str, ...], where: str) -> pd.DataFrame:
    """Typed copy of a raw frame, or LeaderboardError naming the first bad column/row."""
    names = [c.name for c in schema]
    if missing := [n for n in names if n not in raw.columns]:
        raise LeaderboardError(f"{where}: missing column(s) {missing}")
    if unknown := [n for n in raw.columns if n not in names]:
        raise LeaderboardError(f"{where}: unknown column(s) {unknown}")
    out = pd.DataFrame(index=raw.index)
    for col in schema:
        text = raw[col.name].astype(str).str.strip()
        values, bad = _convert(text, col)
        if not bad.any():
            bad = _out_of_range(values, col)
        if bad.any():
            i = int(np.flatnonzero(bad.to_numpy())[0])
            raise LeaderboardError(f"{where}: row {i + 1}, column {col.name!r}: bad value {text.iloc[i]!r} "
                                   f"(expected {col.dtype}: {col.allowed})")
        out[col.name] = values
    own = ~out["submission"] & ~out["method"].isin(KNOWN_METHODS)
    slug = out["method"].str.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*")
    if own.any() or not slug.all():
        i = int(np.flatnonzero((own | ~slug).to_numpy())[0])
        raise LeaderboardError(f"{where}: row {i + 1}: method {out['method'].iloc[i]!r} is not a known method "
                               "(names.KNOWN_METHODS) and the row is not a submission, or is not a plain name")
    dup = out.duplicated(list(unique), keep=False)
    if dup.any():
        raise LeaderboardError(f"{where}: duplicate key {dict(out.loc[dup, list(unique)].iloc[0])}")
    return out


def _convert(text: pd.Series, col: Column) -> tuple[pd.Series, pd.Series]:
    """(values, bad-mask) for one text column by dtype; empty cells are bad unless nullable."""
    empty = text == ""
    if col.dtype in ("str", "date"):
        bad = empty & (not col.nullable)
        if col.pattern:
            bad |= ~empty & ~text.str.fullmatch(col.pattern)
        if col.dtype == "date":
            bad |= ~text.map(_is_iso_date)
        return text, bad
    if col.dtype == "bool":
        lowered = text.str.lower()
        return lowered == "true", ~lowered.isin(["true", "false"])
    numbers = pd.to_numeric(text.where(~empty), errors="coerce")
    bad = (numbers.isna() & ~empty) | (empty & (not col.nullable)) | np.isinf(numbers)
    if col.dtype == "int":
        bad |= numbers.notna() & (numbers != numbers.round())
        return numbers.fillna(0).astype("int64"), bad
    return numbers.astype(float), bad


def _is_iso_date(text: str) -> bool:
    """True for an ISO 8601 date or date-time."""
    try:
        datetime.datetime.fromisoformat(text)
    except ValueError:
        return False
    return True


def _out_of_range(values: pd.Series, col: Column) -> pd.Series:
    """Mask of values outside the column's choices or bounds (NaN = N/A passes)."""
    bad = pd.Series(False, index=values.index)
    if col.choices:
        bad |= ~values.isin(col.choices)
    if col.low is not None:
        bad |= values < col.low
    if col.high is not None:
        bad |= values > col.high
    return bad


def _upgrade_results(raw: pd.DataFrame) -> pd.DataFrame:
    """A raw `results.csv` frame in the current layout; an older layout's new columns come empty."""
    if tuple(raw.columns) in RESULTS_LAYOUTS.values():
        return raw.reindex(columns=[c.name for c in RESULTS_SCHEMA], fill_value="")
    return raw  # not a known layout: _parse names the missing or unknown columns


def read_results(path: str | Path) -> pd.DataFrame:
    """The validated, typed `results.csv` (an older schema version read as the current one)."""
    path = Path(path)
    return _parse(_upgrade_results(_read_raw(path)), RESULTS_SCHEMA, RESULTS_KEY, str(path))


def read_viewpoints(path: str | Path) -> pd.DataFrame:
    """The validated, typed `viewpoints.csv`."""
    path = Path(path)
    return _parse(_read_raw(path), VIEWPOINTS_SCHEMA, VIEWPOINTS_UNIQUE, str(path))


# ---------------------------------------------------------------------------------------------
# Upserts
# ---------------------------------------------------------------------------------------------

@contextlib.contextmanager
def _locked(path: Path) -> Iterator[None]:
    """Hold an exclusive advisory lock for `path`; temp files left by a killed writer are removed."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.parent / f".{path.name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        remove_stale_temps(path)
        yield


def _cell(value: object, col: Column) -> str:
    """A Python value as the CSV text of `col` (None/NaN -> empty)."""
    if value is None or (isinstance(value, (float, np.floating)) and math.isnan(value)):
        return ""
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if col.dtype == "float" and isinstance(value, (int, float, np.number)):
        return repr(float(value))
    if isinstance(value, np.integer):
        return str(int(value))
    return str(value)


def _upsert(path: Path, rows: Iterable[dict], schema: tuple[Column, ...], unique: tuple[str, ...],
            replace: tuple[str, ...],
            upgrade: Callable[[pd.DataFrame], pd.DataFrame] = lambda raw: raw) -> pd.DataFrame:
    """Replace every row whose `replace` key is present in `rows` by `rows`; keep all other rows verbatim.

    `upgrade` turns the existing file's raw frame into the current layout first.
    """
    names = [c.name for c in schema]
    rows = list(rows)
    if not rows:
        raise LeaderboardError(f"{path}: no rows to write")
    if bad := [sorted(set(r) ^ set(names)) for r in rows if set(r) != set(names)]:
        raise LeaderboardError(f"{path}: new row has missing or unknown columns {bad[0]}")
    new_raw = pd.DataFrame([[_cell(r[c.name], c) for c in schema] for r in rows], columns=names)
    new = _parse(new_raw, schema, unique, f"{path} (new rows)")
    with _locked(path):
        raw = new_raw
        if path.exists():
            old_raw = upgrade(_read_raw(path))
            old = _parse(old_raw, schema, unique, str(path))
            key = list(replace)
            replaced = pd.MultiIndex.from_frame(old[key]).isin(pd.MultiIndex.from_frame(new[key]))
            raw = pd.concat([old_raw[~replaced], new_raw], ignore_index=True)
        typed = _parse(raw, schema, unique, str(path))
        order = typed.sort_values(list(unique), kind="stable").index
        raw = raw.loc[order].reset_index(drop=True)
        atomic_write(path, lambda f: raw.to_csv(f, index=False))
    return typed.loc[order].reset_index(drop=True)


def upsert_rows(path: str | Path, rows: Iterable[dict]) -> pd.DataFrame:
    """Write result rows (dicts with every `RESULTS_SCHEMA` column) into `results.csv`, replacing same-key rows
    (`RESULTS_KEY`: a run's rows at other update counts stay)."""
    return _upsert(Path(path), rows, RESULTS_SCHEMA, RESULTS_KEY, RESULTS_KEY, _upgrade_results)


def upsert_viewpoints(path: str | Path, rows: Iterable[dict]) -> pd.DataFrame:
    """Write viewpoint rows into `viewpoints.csv`, replacing all earlier rows of the same runs."""
    return _upsert(Path(path), rows, VIEWPOINTS_SCHEMA, VIEWPOINTS_UNIQUE, RUN_KEY)


def read_records(df: pd.DataFrame, results_csv: str | Path) -> dict[str, list[EpisodeRecord]]:
    """Run id -> per-episode records, for the rows of `df` that have a records file; each checked against its row.

    LeaderboardError where a file is malformed, names another run, holds another number of episodes, or
    gives other metrics than its row (the row and the records then come from different evaluations).
    """
    out = {}
    for row in df.itertuples():
        path = episodes.records_path(results_csv, row.profile, row.run_id)
        if not path.exists():
            continue
        try:
            context, recs = episodes.read_records(path)
        except episodes.EpisodeFileError as e:
            raise LeaderboardError(str(e)) from None
        key = dict(task=row.task, method=row.method, submission=bool(row.submission), profile=row.profile,
                   seed=int(row.seed), run_id=row.run_id)
        if {k: context[k] for k in key} != key or len(recs) != row.episodes:
            raise LeaderboardError(f"{path}: holds {len(recs)} episodes of {dict((k, context[k]) for k in key)}, "
                                   f"its row is {key} with {row.episodes} episodes; re-evaluate the run")
        summary = summarise(recs)
        if bad := [m for m in METRICS + LOOKING if not _same(summary[m], getattr(row, m))]:
            raise LeaderboardError(f"{path}: its episodes give {bad[0]} = {summary[bad[0]]!r}, its row "
                                   f"{getattr(row, bad[0])!r}; re-evaluate the run (or restore the matching files)")
        out[row.run_id] = recs
    return out


def _same(a: float, b: float) -> bool:
    """Equal up to float round-off, NaN equal to NaN."""
    return (math.isnan(a) and math.isnan(b)) or math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)

