"""n-step returns along chains of transitions (Sutton & Barto Sec. 7.1; DQfD, Hester et al. 2018).

The released stack learns by 1-step TD (YARR's `update_horizon = 1`): the value of a waypoint k steps
before the reward reaches it only through k soft-updated target nets. With an n-step horizon a stored
row holds the discounted sum of the next m = min(n, steps left in its chain) rewards and the state m
transitions ahead; the layer bootstraps there with gamma^m, or not at all when the chain terminated
inside the horizon. With n >= the chain length every demo row's target is its discounted return to go.

A chain is a run of consecutive rows ending in a `terminal` (no bootstrap) or a `timeout` row (the
episode was cut: bootstrap): a demo's augmented chain (`augment.plan_transitions`) or one online
episode. `n_step_rows` is pure: rows in, rows out, the same count.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import torch

from ota_skill.agents.replay import ReplayElement

RETURN_STEPS = ReplayElement("return_steps", (), np.int64)
"""Transitions summed in a row's stored rewards m (1..n): the exponent of gamma on its bootstrap."""


def chain_ends(terminal: torch.Tensor, timeout: torch.Tensor) -> list[int]:
    """Index one past the last row of each chain (rows ending in terminal or timeout), in order."""
    end = (terminal.bool() | timeout.bool()).reshape(-1)
    if len(end) and not bool(end[-1]):
        raise ValueError("the last row ends no chain: every chain must end in a terminal or a timeout row")
    return [int(i) + 1 for i in torch.nonzero(end).reshape(-1)]


def n_step_rows(rows: Mapping[str, torch.Tensor], terminal: torch.Tensor, timeout: torch.Tensor, n: int,
                gamma: float, reward_keys: Sequence[str],
                next_keys: Sequence[str]) -> tuple[dict[str, torch.Tensor], torch.Tensor, torch.Tensor]:
    """Rows (T, ...) of consecutive chains -> their n-step rows, plus terminal and timeout (T,).

    Row t of a chain with L rows sums m = min(n, L - t) rewards: each `reward_keys` field becomes
    sum_{i<m} gamma^i r_{t+i}; each `next_keys` field and the terminal / timeout flags are row t+m-1's;
    `RETURN_STEPS` holds m. Every other field is row t's. n = 1 returns the rows unchanged (m = 1).
    """
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    t_all = len(terminal)
    last = torch.empty(t_all, dtype=torch.long)
    steps = torch.empty(t_all, dtype=torch.long)
    start = 0
    for end in chain_ends(terminal, timeout):
        t = torch.arange(start, end)
        steps[t] = torch.clamp(end - t, max=n)
        last[t] = t + steps[t] - 1
        start = end
    out = {k: v.clone() for k, v in rows.items()}
    for key in reward_keys:
        r = rows[key].double()
        total = torch.zeros(t_all, dtype=torch.float64)
        for i in range(n):
            take = steps > i
            total[take] += gamma ** i * r[torch.arange(t_all)[take] + i]
        out[key] = total.to(rows[key].dtype)
    for key in next_keys:
        out[key] = rows[key][last]
    out[RETURN_STEPS.name] = steps
    return out, terminal.bool()[last], timeout.bool()[last]
