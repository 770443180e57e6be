"""Each method's per-task means over seeds, the cells of the task tables: the mean, its bootstrap interval, its
episode count, whether it falls short of its profile's protocol, and the averages built on them (the ranks:
`aggregates.interval_ranks`)."""
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ota_skill.evaluation.intervals import bootstrap_interval
from ota_skill.evaluation.metrics import EpisodeRecord, episode_values
from ota_skill.leaderboard.display import SHORT_MARK, estimate
from ota_skill.names import TASKS
from ota_skill.protocol import MAX_STEPS
from ota_skill.training import profiles

_BINARY = ("sr", "ef", "to")
"""Rates of an outcome per episode: a row's rate and episode count give its episodes' outcomes exactly."""


@dataclass(frozen=True)
class Cell:
    """One task cell of a method: its mean over seeds and what that rests on."""

    mean: float
    std: float
    """Population std over seeds."""
    seed_means: tuple[float, ...]
    """Each seed's metric (its row's value)."""
    values: list[np.ndarray] | None
    """Per seed, the episode values (`metrics.episode_values`); None where unknown."""
    episodes: tuple[int, ...]
    """Episodes per seed."""
    short: bool
    """Fewer episodes per seed or fewer seeds than the profile's protocol (`Profile.episodes` / `.seeds`)."""

    @property
    def count(self) -> str:
        """`episodes×seeds`, e.g. 10×1 (a range of episodes where seeds differ)."""
        lo, hi = min(self.episodes), max(self.episodes)
        return f"{lo if lo == hi else f'{lo}–{hi}'}×{len(self.episodes)}"


def _row_values(row, metric: str, records: dict[str, list[EpisodeRecord]]) -> np.ndarray | None:
    """A results row's per-episode values of `metric`: from its records, else rebuilt where the row determines them.

    Without records: a binary metric (`_BINARY`) from its rate and episode count (the bootstrap of a 0/1
    sample depends on its counts only, so the interval is the one the records would give); EL of a row
    without a success (every episode counts `MAX_STEPS`); nothing else.
    """
    if row.run_id in records:
        values = episode_values(metric, records[row.run_id])
        return None if values is None else np.asarray(values, dtype=float)
    n = int(row.episodes)
    if metric in _BINARY:
        k = round(getattr(row, metric) * n)
        if abs(getattr(row, metric) * n - k) > 1e-6:  # not a count of episodes: the row is not a plain rate
            return None
        return np.concatenate([np.ones(k), np.zeros(n - k)])
    if metric == "el" and row.sr == 0:
        return np.full(n, float(MAX_STEPS))
    return None


def _task_cell(rows: pd.DataFrame, metric: str, records: dict[str, list[EpisodeRecord]]) -> Cell:
    """The cell of one method's rows (one per seed) of one task."""
    values = [_row_values(r, metric, records) for r in rows.itertuples()]
    profile = rows.profile.iloc[0]
    episodes = tuple(int(e) for e in rows.episodes)
    protocol = profiles.PROFILES.get(profile)
    short = protocol is not None and (min(episodes) < protocol.episodes or len(rows) < protocol.seeds)
    return Cell(float(rows[metric].mean()), float(rows[metric].std(ddof=0)), tuple(float(v) for v in rows[metric]),
                 None if any(v is None for v in values) else values, episodes, short)


def method_cells(df: pd.DataFrame, method: str, sub: bool, metric: str,
                  records: dict[str, list[EpisodeRecord]]) -> dict[str, Cell]:
    """Task -> cell of one method (tasks in `TASKS` order)."""
    rows = df[(df.method == method) & (df.submission == sub)]
    return {t: _task_cell(rows[rows.task == t], metric, records) for t in TASKS if (rows.task == t).any()}


def interval_name(method: str, sub: bool, profile: str, metric: str, tasks: Iterable[str]) -> str:
    """What seeds an interval's generator: the method, profile, metric and tasks it covers."""
    return "/".join([profile, method, str(sub), metric, *tasks])


def cell_text(cell: Cell, name: str, digits: int = 2) -> str:
    """A task cell: mean, interval (bootstrap; ± std over seeds without per-episode values), count, mark."""
    interval = bootstrap_interval([cell.values], name) if cell.values is not None else None
    spread = cell.std if len(cell.episodes) > 1 else None
    return f"{estimate(cell.mean, interval, spread, digits)} ({cell.count}){f' {SHORT_MARK}' if cell.short else ''}"


def average(cells: dict[str, Cell], name: str, digits: int = 2) -> tuple[str, float]:
    """Mean over the tasks' cells with its interval (stratified bootstrap; ± std over tasks without per-episode
    values in every cell), as text, and the mean."""
    means = np.array([c.mean for c in cells.values()])
    per_episode = all(c.values is not None for c in cells.values())
    interval = bootstrap_interval([c.values for c in cells.values()], name) if per_episode else None
    return estimate(float(means.mean()), interval, None if per_episode else float(means.std(ddof=0)), digits), \
        float(means.mean())


def complete(cells: dict[str, Cell], tasks: list[str]) -> bool:
    """Whether a method's cells cover every task of the table at its profile's protocol (it may be ranked)."""
    return set(cells) == set(tasks) and not any(c.short for c in cells.values())


def tasks_text(cells: dict[str, Cell], tasks: list[str]) -> str:
    """`(k tasks)`, marked where the cells are not `complete`."""
    return f"({len(cells)} task{'s' * (len(cells) != 1)}){'' if complete(cells, tasks) else f' {SHORT_MARK}'}"


def counts(cells: dict[str, Cell], tasks: list[str]) -> str:
    """What a task-averaged row rests on: `episodes×seeds` (where the same for all its tasks) and the task count."""
    return f"{'/'.join(sorted({c.count for c in cells.values()}))} {tasks_text(cells, tasks)}"

