"""Bootstrap confidence intervals over evaluation episodes and seeds, as rliable reports them (Agarwal et al., 2021).

A cell of the leaderboard is a mean over seeds of each seed's mean over episodes; a row's
average is the mean of its task cells. `bootstrap_interval` resamples what these means rest
on: stratified by task (each task keeps its cell), then seeds with replacement (where there
are several), then each drawn seed's episodes with replacement, and takes the percentile
interval of the statistic over `RESAMPLES` draws. Each interval has its own generator, seeded
from its name (`stable_seed`), so an interval does not change when other rows are added and the
generated tables are reproducible.

A percentile interval cannot be wider than the data: where every episode has the same outcome
(0 of 10 successes) it is a single point.
"""

from __future__ import annotations

import hashlib

import numpy as np

CONFIDENCE = 0.95
"""Coverage of the intervals."""
RESAMPLES = 10_000
"""Bootstrap draws per interval."""


def stable_seed(name: str) -> int:
    """A 64-bit generator seed from a name (the same on every machine and Python run)."""
    return int.from_bytes(hashlib.sha256(name.encode()).digest()[:8], "little")


def bootstrap_interval(tasks: list[list[np.ndarray]], name: str, resamples: int = RESAMPLES,
                       confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Percentile interval of mean_task(mean_seed(mean_episode)) for `tasks`: per task, per seed, episode values.

    Stratified by task; two-stage within a task: seeds with replacement, then the drawn seeds' episodes
    with replacement (one seed: episodes only). `name` seeds the generator.
    """
    if not tasks or any(not seeds or any(len(x) == 0 for x in seeds) for seeds in tasks):
        raise ValueError("bootstrap_interval needs at least one task, each with seeds that have episodes")
    if not 0 < confidence < 1 or resamples < 1:
        raise ValueError(f"confidence must lie in (0, 1) and resamples be >= 1, got {confidence}, {resamples}")
    rng = np.random.default_rng(stable_seed(name))
    total = np.zeros(resamples)
    for seeds in tasks:
        values = [np.asarray(x, dtype=float) for x in seeds]
        slots = np.zeros((resamples, len(values)))
        for j in range(len(values)):
            drawn = rng.integers(0, len(values), resamples) if len(values) > 1 else np.zeros(resamples, int)
            for s, x in enumerate(values):
                means = x[rng.integers(0, len(x), (resamples, len(x)))].mean(axis=1)
                slots[:, j] = np.where(drawn == s, means, slots[:, j])
        total += slots.mean(axis=1)
    total /= len(tasks)
    tail = 100 * (1 - confidence) / 2
    low, high = np.percentile(total, [tail, 100 - tail])
    return float(low), float(high)
