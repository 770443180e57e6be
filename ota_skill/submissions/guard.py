"""What a submission's code may not do while it loads: read pickles; its weights are read as safetensors only."""

from __future__ import annotations

import contextlib
import pickle
from pathlib import Path

import torch
from safetensors import SafetensorError
from safetensors.torch import load, load_file

from ota_skill.submissions.errors import SubmissionError


def load_weights(path: str | Path, data: bytes | None = None) -> dict[str, torch.Tensor]:
    """Read a safetensors weights file (from `data`, its bytes, when given); anything else (a pickle, a torch.save
    file) is refused."""
    try:
        return load_file(str(path)) if data is None else load(data)
    except (SafetensorError, OSError, ValueError) as e:
        raise SubmissionError(f"{path}: not a safetensors file ({e}); pickled weights are refused, "
                              f"save them with safetensors.torch.save_file") from None


@contextlib.contextmanager
def no_unpickling():
    """Make pickle.load(s) and torch.load raise while submission code is imported and built."""
    def refuse(*args, **kwargs):
        raise SubmissionError("submission code tried to unpickle an object; use safetensors weights")

    saved = pickle.load, pickle.loads, torch.load
    pickle.load = pickle.loads = torch.load = refuse
    try:
        yield
    finally:
        pickle.load, pickle.loads, torch.load = saved
