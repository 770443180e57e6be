"""A training run's checkpoint file: ``checkpoint.safetensors`` in the run directory, written atomically.

It holds both layers' tensors (online and target networks, Adam state), the torch RNG state (``rng.torch``) and,
in its metadata (``trainer``), the trainer's counters and the replay RNG state. The trainer writes it
(`ota_skill.training.trainer`); loading a policy (`ota_skill.agents.stack.load_policy`), the benchmark and a
submission export read it, none of them through the trainer.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import torch
from safetensors import safe_open
from safetensors.torch import load_file, save_file

from ota_skill.utils.files import atomic_path

CHECKPOINT = "checkpoint.safetensors"
"""File name of the latest checkpoint in a run directory."""


def kept_checkpoint(updates: int) -> str:
    """File name of the checkpoint a run keeps at `updates` (a profile's `eval_at`), beside the latest one."""
    return f"checkpoint_{updates:06d}.safetensors"


def save_checkpoint(run_dir: Path, state: Mapping[str, torch.Tensor], counters: dict,
                    replay_rng: np.random.Generator, name: str = CHECKPOINT) -> None:
    """A stack's `state` (its `state_dict`), the torch RNG and (metadata) counters + replay RNG state, in one
    atomically replaced file (`name`: the latest checkpoint, or a kept one)."""
    tensors = {k: v.detach().contiguous().cpu() for k, v in state.items()}
    tensors["rng.torch"] = torch.get_rng_state()
    meta = {"trainer": json.dumps({**counters, "replay_rng": replay_rng.bit_generator.state})}
    with atomic_path(run_dir / name) as tmp:
        save_file(tensors, str(tmp), metadata=meta)


def read_checkpoint(run_dir: Path, name: str = CHECKPOINT) -> tuple[dict[str, torch.Tensor], dict]:
    """Tensors and trainer state of a run's checkpoint (the latest, or the kept one `name`)."""
    path = Path(run_dir) / name
    with safe_open(str(path), framework="pt") as f:
        meta = json.loads(f.metadata()["trainer"])
    return load_file(str(path)), meta
