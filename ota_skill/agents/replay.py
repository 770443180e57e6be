"""Prioritised experience replay (PER, Schaul et al. 2016) as the released code's YARR buffer (docs/method.md
section 2).

Stored fields are declared once as `ReplayElement`s; `terminal` (the episode ended: no bootstrap) and
`timeout` (the episode was cut: bootstrap) are always stored, apart. Sampling is proportional to the
stored priority p_i = priority_i ** alpha through a sum tree, stratified over the batch; new
transitions get the largest priority stored so far (1.0 at start). Importance weights follow YARR's
`loss_weights`: w_i = (1 / sqrt(P_i)) ** beta, normalised by the batch maximum. Storage is numpy;
`sample` returns torch tensors.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import torch

RESERVED = ("terminal", "timeout", "indices", "weights", "probabilities")
"""Keys the buffer owns: the two episode-end flags and the sampling outputs."""


@dataclass(frozen=True)
class ReplayElement:
    """One stored field: its name, per-transition shape and numpy dtype."""

    name: str
    """Key in `add` and `sample`."""
    shape: tuple[int, ...]
    """Shape of one transition's value (() for a scalar)."""
    dtype: type | np.dtype
    """Numpy dtype it is stored in."""


class SumTree:
    """A complete binary tree whose internal nodes hold the sum of their leaves (vectorised numpy)."""

    def __init__(self, capacity: int):
        self.depth = max(1, int(np.ceil(np.log2(capacity))))
        self.first_leaf = 1 << self.depth
        self.nodes = np.zeros(2 * self.first_leaf, dtype=np.float64)

    @property
    def total(self) -> float:
        """Sum of every leaf."""
        return float(self.nodes[1])

    def get(self, indices: np.ndarray) -> np.ndarray:
        """Leaf values at `indices`."""
        return self.nodes[self.first_leaf + indices]

    def set(self, indices: np.ndarray, values: np.ndarray) -> None:
        """Write leaf values and refresh their ancestors."""
        node = self.first_leaf + np.asarray(indices, dtype=np.int64)
        self.nodes[node] = values
        for _ in range(self.depth):
            node = np.unique(node // 2)
            self.nodes[node] = self.nodes[2 * node] + self.nodes[2 * node + 1]

    def find(self, mass: np.ndarray) -> np.ndarray:
        """Leaf index i whose cumulative range [sum_{j<i}, sum_{j<=i}) holds each of `mass` (in [0, total))."""
        mass = np.minimum(np.asarray(mass, dtype=np.float64), np.nextafter(self.total, 0.0))
        node = np.ones_like(mass, dtype=np.int64)
        for _ in range(self.depth):
            left = 2 * node
            left_sum = self.nodes[left]
            go_left = mass < left_sum
            mass = np.where(go_left, mass, mass - left_sum)
            node = np.where(go_left, left, left + 1)
        return node - self.first_leaf


class PrioritizedReplayBuffer:
    """Fixed-capacity circular buffer of declared fields with proportional prioritised sampling."""

    def __init__(self, elements: Sequence[ReplayElement], capacity: int, alpha: float = 0.7, beta: float = 1.0,
                 rng: np.random.Generator | None = None):
        clash = [e.name for e in elements if e.name in RESERVED]
        if clash:
            raise ValueError(f"replay element names {clash} are reserved ({RESERVED})")
        if capacity <= 0:
            raise ValueError(f"capacity must be positive, got {capacity}")
        self.elements = (*elements, ReplayElement("terminal", (), np.bool_), ReplayElement("timeout", (), np.bool_))
        self.capacity, self.alpha, self.beta = capacity, alpha, beta
        self.rng = rng if rng is not None else np.random.default_rng()
        self.storage = {e.name: np.zeros((capacity, *e.shape), dtype=e.dtype) for e in self.elements}
        self.tree = SumTree(capacity)
        self.max_priority = 1.0
        self.cursor = 0
        self.size = 0

    def __len__(self) -> int:
        """Number of transitions stored."""
        return self.size

    def add(self, transition: Mapping[str, np.ndarray | torch.Tensor], terminal: np.ndarray | torch.Tensor,
            timeout: np.ndarray | torch.Tensor) -> np.ndarray:
        """Store n transitions (every declared field, leading axis n) at max priority; return their slots."""
        values = {**transition, "terminal": terminal, "timeout": timeout}
        missing = [e.name for e in self.elements if e.name not in values]
        if missing:
            raise KeyError(f"transition lacks declared fields {missing}")
        n = _numpy(terminal).reshape(-1).shape[0]
        if n > self.capacity:
            raise ValueError(f"cannot add {n} transitions to a buffer of capacity {self.capacity}")
        slots = (self.cursor + np.arange(n)) % self.capacity
        for e in self.elements:
            v = np.asarray(_numpy(values[e.name]))
            if v.shape != (n, *e.shape):
                raise ValueError(f"field {e.name!r}: expected shape {(n, *e.shape)}, got {v.shape}")
            self.storage[e.name][slots] = v.astype(e.dtype, copy=False)
        self.tree.set(slots, np.full(n, self.max_priority))
        self.cursor = int((self.cursor + n) % self.capacity)
        self.size = min(self.size + n, self.capacity)
        return slots

    def sample(self, batch_size: int) -> dict[str, torch.Tensor]:
        """Stratified proportional sample: every field plus `indices`, `probabilities` and importance `weights`."""
        if self.size == 0:
            raise RuntimeError("cannot sample from an empty replay buffer")
        total = self.tree.total
        mass = (np.arange(batch_size) + self.rng.random(batch_size)) * (total / batch_size)
        indices = np.minimum(self.tree.find(mass), self.size - 1)
        probabilities = self.tree.get(indices) / total
        inv_sqrt = 1.0 / np.sqrt(probabilities + 1e-10)
        weights = (inv_sqrt / inv_sqrt.max()) ** self.beta
        batch = {name: torch.from_numpy(store[indices]) for name, store in self.storage.items()}
        batch["indices"] = torch.from_numpy(indices.astype(np.int64))
        batch["probabilities"] = torch.from_numpy(probabilities.astype(np.float32))
        batch["weights"] = torch.from_numpy(weights.astype(np.float32))
        return batch

    def update_priorities(self, indices: np.ndarray | torch.Tensor, priorities: np.ndarray | torch.Tensor) -> None:
        """Set the priorities of sampled slots; they are stored raised to alpha."""
        p = np.asarray(_numpy(priorities), dtype=np.float64) ** self.alpha
        if not np.isfinite(p).all() or (p < 0).any():
            raise ValueError("priorities must be finite and non-negative")
        self.tree.set(np.asarray(_numpy(indices), dtype=np.int64), p)
        self.max_priority = max(self.max_priority, float(p.max(initial=0.0)))


def _numpy(x: np.ndarray | torch.Tensor | float | bool) -> np.ndarray:
    """A numpy view of a tensor (moved to CPU) or array-like."""
    return x.detach().cpu().numpy() if isinstance(x, torch.Tensor) else np.asarray(x)
