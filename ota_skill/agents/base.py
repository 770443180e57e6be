"""The agent interface every method implements (YARR's `Agent`): build, act, update, reset, save, load."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import torch


@dataclass
class ActResult:
    """What `Agent.act` returns: the env action, what to store in replay, and extras for the next stage."""

    action: torch.Tensor
    """Batched env action (N, ...), world frame: (N, 2) for observe, (N, 8) for act."""
    replay_elements: dict[str, torch.Tensor] = field(default_factory=dict)
    """Per-transition values to store, keyed by replay element name."""
    info: dict[str, torch.Tensor] = field(default_factory=dict)
    """Values the caller may pass on (e.g. NBV's world ROI centre for NBP); not stored."""


class Agent(ABC):
    """A learning agent: the trainer builds it, asks it to act and to update, and checkpoints it."""

    @abstractmethod
    def build(self, training: bool, device: torch.device | str = "cpu") -> None:
        """Create networks (and optimisers when training) on `device`."""

    @abstractmethod
    def act(self, obs: Mapping[str, torch.Tensor], deterministic: bool = True) -> ActResult:
        """Choose a batched action for a batched observation."""

    @abstractmethod
    def update(self, step: int, batch: Mapping[str, torch.Tensor]) -> dict[str, float]:
        """One gradient step on a replay batch; return scalar summaries keyed `losses/...` or `train/...`."""

    @abstractmethod
    def reset(self) -> None:
        """Forget per-episode state (called at every env reset)."""

    @abstractmethod
    def save(self, path: str | Path) -> None:
        """Write the weights (and optimiser state) to `path` as safetensors."""

    @abstractmethod
    def load(self, path: str | Path) -> None:
        """Read weights written by `save`."""
