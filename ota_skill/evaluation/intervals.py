"""Aggregates over tasks, training seeds and episodes with stratified bootstrap intervals, as rliable reports them
(Agarwal et al., *Deep RL at the Edge of the Statistical Precipice*, NeurIPS 2021), for the few runs a CPU grid has.

A *run* is one training seed of a method on a task; its score is the mean of its evaluation episodes' values. Per
task the runs are a list of per-episode arrays. The statistics, each a function of the runs' scores per task:

- `mean_score`: the mean over tasks of the mean over a task's runs (rliable's `aggregate_mean`, the paper's "On
  Average");
- `iqm`: the interquartile mean of all runs of all tasks pooled, the middle 50% after dropping `int(n / 4)` scores
  at each end (rliable's `aggregate_iqm`, `scipy.stats.trim_mean(..., 0.25)`);
- `probability_of_improvement`: P(X > Y) of a run of X over a run of Y on the same task, ties counting one half (the
  Mann-Whitney U statistic over the pairs of runs), averaged over the tasks both have (rliable's
  `probability_of_improvement`).

`run_draws` resamples what a run's score rests on: stratified by task (every task keeps its runs' count), the runs
with replacement (where there are several), then each drawn run's episodes with replacement (rliable resamples runs
only; with one seed per task its intervals would be points, and the episodes are the noise a 10-episode evaluation
has). With one episode per run the two are the same bootstrap. Each statistic's interval is the percentile interval
of its value over `RESAMPLES` draws (rliable's default method). Each set of draws has its own generator, seeded from
its name (`stable_seed`), so an interval does not change when other rows are added and the generated tables are
reproducible; two methods' draws are independent (rliable's `StratifiedIndependentBootstrap` for pairs).

A percentile interval cannot be wider than the data: where every episode has the same outcome (0 of 10 successes)
the mean's interval is a single point.

Implemented on numpy rather than importing rliable 1.2.0: its dependency arch (7.2, the newest it allows) does not
import under the pandas 3 the stack pins, and its bootstrap has no episode level. `tests/test_intervals.py` holds
rliable's answers on a fixed example, computed once in a scratch environment.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence

import numpy as np

CONFIDENCE = 0.95
"""Coverage of the intervals."""
RESAMPLES = 10_000
"""Bootstrap draws per interval."""
IQM_CUT = 0.25
"""Share of the pooled run scores dropped at each end by the interquartile mean."""

Runs = Sequence[Sequence[np.ndarray]]
"""Per task, per run (training seed), the episode values."""


def stable_seed(name: str) -> int:
    """A 64-bit generator seed from a name (the same on every machine and Python run)."""
    return int.from_bytes(hashlib.sha256(name.encode()).digest()[:8], "little")


def _checked(tasks: Runs, resamples: int = 1, confidence: float = CONFIDENCE) -> list[list[np.ndarray]]:
    """`tasks` as float arrays; ValueError where a task has no runs, a run no episodes, or the settings are off."""
    if not tasks or any(not seeds or any(len(x) == 0 for x in seeds) for seeds in tasks):
        raise ValueError("the bootstrap needs at least one task, each with seeds that have episodes")
    if not 0 < confidence < 1 or resamples < 1:
        raise ValueError(f"confidence must lie in (0, 1) and resamples be >= 1, got {confidence}, {resamples}")
    return [[np.asarray(x, dtype=float) for x in seeds] for seeds in tasks]


def run_scores(tasks: Runs) -> list[np.ndarray]:
    """Per task, the runs' scores (each run's mean over its episodes), shape (runs,)."""
    return [np.array([x.mean() for x in seeds]) for seeds in _checked(tasks)]


def run_draws(tasks: Runs, name: str, resamples: int = RESAMPLES) -> list[np.ndarray]:
    """Per task, bootstrap draws of its runs' scores, shape (resamples, runs): the runs drawn with replacement (one
    run: itself), then each drawn run's episodes with replacement. `name` seeds the generator."""
    values = _checked(tasks, resamples)
    rng = np.random.default_rng(stable_seed(name))
    out = []
    for seeds in values:
        slots = np.zeros((resamples, len(seeds)))
        for j in range(len(seeds)):
            drawn = rng.integers(0, len(seeds), resamples) if len(seeds) > 1 else np.zeros(resamples, int)
            for s, x in enumerate(seeds):
                means = x[rng.integers(0, len(x), (resamples, len(x)))].mean(axis=1)
                slots[:, j] = np.where(drawn == s, means, slots[:, j])
        out.append(slots)
    return out


def mean_score(scores: Sequence[np.ndarray]) -> np.ndarray:
    """Mean over tasks of the mean over each task's runs; `scores` per task (..., runs): points or draws."""
    return np.mean([s.mean(axis=-1) for s in scores], axis=0)


def iqm(scores: Sequence[np.ndarray]) -> np.ndarray:
    """Interquartile mean of every run of every task pooled (drop `int(IQM_CUT * n)` at each end, mean the rest)."""
    pooled = np.sort(np.concatenate(list(scores), axis=-1), axis=-1)
    n = pooled.shape[-1]
    cut = int(IQM_CUT * n)
    return pooled[..., cut:n - cut].mean(axis=-1)


def probability_of_improvement(x: Sequence[np.ndarray], y: Sequence[np.ndarray]) -> np.ndarray:
    """P(a run of X scores above a run of Y on the same task), ties one half, averaged over the tasks; `x` and `y`
    per task (..., runs), the same tasks in the same order, with the same leading axes."""
    if len(x) != len(y) or not x:
        raise ValueError(f"probability_of_improvement needs the same tasks on both sides, got {len(x)} and {len(y)}")
    per_task = []
    for a, b in zip(x, y):
        a, b = a[..., :, None], b[..., None, :]
        per_task.append((a > b).mean(axis=(-2, -1)) + 0.5 * (a == b).mean(axis=(-2, -1)))
    return np.mean(per_task, axis=0)


def percentile_interval(draws: np.ndarray, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """The central `confidence` percentile interval of a statistic's bootstrap draws."""
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence}")
    tail = 100 * (1 - confidence) / 2
    low, high = np.percentile(draws, [tail, 100 - tail])
    return float(low), float(high)


def bootstrap_interval(tasks: Runs, name: str, resamples: int = RESAMPLES,
                       confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Percentile interval of `mean_score` for `tasks` (per task, per seed, episode values) over `run_draws`."""
    _checked(tasks, resamples, confidence)
    return percentile_interval(mean_score(run_draws(tasks, name, resamples)), confidence)
