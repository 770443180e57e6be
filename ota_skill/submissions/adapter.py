"""`FlatPolicy`: a policy trained on exported demos, one 10-wide action per observation, as a submission.

A policy trained on ``python -m ota_skill.demos export`` data maps the state vector and the moving camera's picture
(`ota_skill.demos.export.features`) to one `ota_skill.sim.actions.FLAT_ACTION` row ``[x, y, z, qw, qx, qy, qz,
gripper_open, theta, phi]``, whatever the phase. The contract (`contract`) wants two calls instead: ``observe``
returns the viewpoint (1, 2) and ``act`` the gripper target (1, 8), a unit quaternion, every value inside the
task's ranges, where nothing is clipped for it. `FlatPolicy` splits the row by phase and makes it valid: the
viewpoint and the position clipped into the task's contract (`Contract.of_task`), the quaternion normalised,
gripper_open clipped to [0, 1]; a row that is not finite, or a quaternion of zero norm, is a ValueError (the
evaluation then stops with it, as for any exception of a policy).

A submission's ``policy.py`` subclasses it (see ``docs/train-your-own-policy.md``)::

    class Policy(FlatPolicy):
        def __init__(self, weights, task):
            net = MyNet()
            net.load_state_dict(weights)
            super().__init__(net.eval(), task)
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch

from ota_skill.demos.export.features import image, state_vector
from ota_skill.sim.actions import FLAT_ACTION, FLAT_POSE, FLAT_VIEW
from ota_skill.submissions.contract import Contract

MIN_QUATERNION_NORM = 1e-6
"""A predicted quaternion shorter than this has no direction to normalise to."""


class FlatPolicy:
    """A `model(state (1, D) float32, picture) -> (1, 10)` as the contract's ``reset`` / ``observe`` / ``act``.

    The picture is the active camera's RGB as the observation has it, (1, H, W, 3) uint8 (what a ManiSkill export
    stores), or with `channels_first` (1, 3, H, W) float32 in [0, 1] (what `LeRobotDataset` yields). A model with a
    ``reset()`` has it called at each episode's start. `contract` defaults to the task's (`Contract.of_task`).
    """

    camera_set = "active"

    def __init__(self, model: Callable, task: str, contract: Contract | None = None, channels_first: bool = False):
        self.model, self.task, self.channels_first = model, task, channels_first
        self.contract = contract if contract is not None else Contract.of_task(task)

    def reset(self) -> None:
        """A new episode: the model's own ``reset``, where it has one."""
        if callable(getattr(self.model, "reset", None)):
            self.model.reset()

    def observe(self, obs: dict) -> torch.Tensor:
        """The viewpoint (1, 2) of the model's row, clipped into the viewpoint grid."""
        return self.view(self.row(obs))

    def act(self, obs: dict) -> torch.Tensor:
        """The gripper target (1, 8) of the model's row, made valid (`pose`)."""
        return self.pose(self.row(obs))

    def row(self, obs: dict) -> torch.Tensor:
        """The model's (1, 10) row for an observation, checked for shape and finite values."""
        picture = torch.as_tensor(image(obs))
        if self.channels_first:
            picture = picture.permute(0, 3, 1, 2).float() / 255.0
        with torch.no_grad():
            out = self.model(torch.as_tensor(state_vector(obs), dtype=torch.float32), picture)
        out = torch.as_tensor(np.asarray(out) if not torch.is_tensor(out) else out).detach().to(torch.float32).cpu()
        if out.shape != (1, len(FLAT_ACTION)):
            raise ValueError(f"the model returned shape {tuple(out.shape)}; expected (1, {len(FLAT_ACTION)}) "
                             f"{list(FLAT_ACTION)}")
        if not torch.isfinite(out).all():
            raise ValueError(f"the model returned a NaN or inf: {out.tolist()}")
        return out

    def view(self, row: torch.Tensor) -> torch.Tensor:
        """A row's viewpoint part, clipped into the contract's grid bounds."""
        lo, hi = torch.tensor(self.contract.view_low), torch.tensor(self.contract.view_high)
        return torch.maximum(torch.minimum(row[:, FLAT_VIEW], hi), lo).contiguous()

    def pose(self, row: torch.Tensor) -> torch.Tensor:
        """A row's gripper-target part: the position clipped into the workspace, the quaternion normalised,
        gripper_open clipped to [0, 1]."""
        pose = row[:, FLAT_POSE]
        lo, hi = torch.tensor(self.contract.workspace_low), torch.tensor(self.contract.workspace_high)
        xyz = torch.maximum(torch.minimum(pose[:, :3], hi), lo)
        norm = pose[:, 3:7].norm(dim=-1, keepdim=True)
        if (norm < MIN_QUATERNION_NORM).any():
            raise ValueError(f"the model returned a quaternion of norm {float(norm.min()):.3g}; it has no "
                             f"direction to normalise to")
        return torch.cat([xyz, pose[:, 3:7] / norm, pose[:, 7:].clamp(0.0, 1.0)], -1).contiguous()
