"""The env a training run steps and renders its demos in."""

from __future__ import annotations

import torch

from ota_skill import tasks

TRAIN_OBS_MODE = "rgb+depth"
"""What training renders: the agents read RGB-D only (segmentation would cost a second picture per camera)."""


def make_env(task: str, camera_set: str, num_envs: int = 1):
    """A training/rendering env of a task and camera set (CPU rendering without CUDA; more than one env: the GPU
    simulation)."""
    kwargs = {} if torch.cuda.is_available() else {"render_backend": "cpu"}
    if num_envs > 1:
        kwargs.update(num_envs=num_envs, sim_backend="physx_cuda")
    return tasks.make(task, camera_set=camera_set, obs_mode=TRAIN_OBS_MODE, **kwargs)
