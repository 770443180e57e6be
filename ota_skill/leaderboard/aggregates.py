"""A run's aggregates over its task cells, the comparisons between runs and the ranks the intervals allow.

Per run (a method or submission of a table): the mean over tasks the paper prints and the interquartile mean, each
with its stratified bootstrap interval over tasks, seeds and episodes (`ota_skill.evaluation.intervals`), and the
probability that it improves on another run. A row's rank (`interval_ranks`) is 1 + the rows whose
interval of the average lies wholly above its own (printed ends): it counts the rows measurably better, so no order
is claimed that the intervals do not back.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ota_skill.evaluation import intervals
from ota_skill.leaderboard.display import estimate
from ota_skill.leaderboard.task_means import Cell

UNRANKED = "–"
"""The rank cell of a row without an interval of its average."""


@dataclass(frozen=True)
class Aggregate:
    """A run's mean and IQM over its task cells, with what their intervals rest on."""

    tasks: tuple[str, ...]
    mean: float
    iqm: float
    spread: float | None
    """Population std over the task means, where some cell has no per-episode values (so no interval)."""
    points: tuple[np.ndarray, ...]
    """Per task, the seeds' scores (each seed's metric)."""
    draws: tuple[np.ndarray, ...] | None
    """Per task, bootstrap draws of the seeds' scores (`intervals.run_draws`); None without per-episode values."""

    @property
    def mean_interval(self) -> tuple[float, float] | None:
        """95% interval of the mean over tasks."""
        return None if self.draws is None else intervals.percentile_interval(intervals.mean_score(self.draws))

    @property
    def iqm_interval(self) -> tuple[float, float] | None:
        """95% interval of the interquartile mean."""
        return None if self.draws is None else intervals.percentile_interval(intervals.iqm(self.draws))

    def mean_text(self, digits: int = 2) -> str:
        """`mean [low, high]`, or `mean ± std over tasks` without per-episode values."""
        return estimate(self.mean, self.mean_interval, self.spread, digits)

    def iqm_text(self, digits: int = 2) -> str:
        """`iqm [low, high]`, or the bare IQM without per-episode values."""
        return estimate(self.iqm, self.iqm_interval, None, digits)


def aggregate(cells: dict[str, Cell], name: str) -> Aggregate:
    """The aggregate of a run's task cells; `name` seeds its bootstrap draws (`intervals.stable_seed`)."""
    points = tuple(np.asarray(c.seed_means, dtype=float) for c in cells.values())
    per_episode = all(c.values is not None for c in cells.values())
    draws = tuple(intervals.run_draws([c.values for c in cells.values()], name)) if per_episode else None
    means = np.array([c.mean for c in cells.values()])
    return Aggregate(tuple(cells), float(intervals.mean_score(points)), float(intervals.iqm(points)),
                     None if per_episode else float(means.std(ddof=0)), points, draws)


@dataclass(frozen=True)
class Improvement:
    """P(X > Y) of one run over another on the tasks both have, with its interval."""

    probability: float
    interval: tuple[float, float] | None
    tasks: int

    def text(self, digits: int = 2) -> str:
        """`p [low, high]`."""
        return estimate(self.probability, self.interval, None, digits)

    @property
    def verdict(self) -> str:
        """What the interval says: X better (wholly above 1/2), Y better (wholly below) or not told apart."""
        if self.interval is None:
            return "no interval"
        low, high = (round(v, 2) for v in self.interval)
        return "better" if low > 0.5 else "worse" if high < 0.5 else "not told apart"


def improvement(x: Aggregate, y: Aggregate) -> Improvement | None:
    """rliable's probability of improvement of `x` over `y` on their common tasks (None without any)."""
    common = [t for t in x.tasks if t in y.tasks]
    if not common:
        return None

    def pick(agg: Aggregate, arrays: tuple[np.ndarray, ...]) -> list[np.ndarray]:
        return [arrays[agg.tasks.index(t)] for t in common]
    point = float(intervals.probability_of_improvement(pick(x, x.points), pick(y, y.points)))
    interval = None
    if x.draws is not None and y.draws is not None:
        draws = intervals.probability_of_improvement(pick(x, x.draws), pick(y, y.draws))
        interval = intervals.percentile_interval(draws)
    return Improvement(point, interval, len(common))


def interval_ranks(spans: list[tuple[float, float] | None], higher_is_better: bool, digits: int = 2) -> list[str]:
    """Each row's rank: 1 + the number of rows measurably better, whose interval (as printed, `digits`) lies wholly
    above its own (wholly below, for lower-is-better; ends that touch overlap); `UNRANKED` for a row without an
    interval (None)."""
    shown = [None if s is None else sorted(round(v if higher_is_better else -v, digits) for v in s) for s in spans]
    known = [s for s in shown if s is not None]
    return [UNRANKED if s is None else str(1 + sum(other[0] > s[1] for other in known)) for s in shown]
