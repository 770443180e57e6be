"""The two phases' actions: their gymnasium spaces and the check of an action against them.

observe: ``view`` (N, 2), theta and phi (rad, world frame) inside the viewpoint grid. act: ``pose`` (N, 8),
``[x, y, z, qw, qx, qy, qz, gripper_open]`` in the world frame: the position inside the workspace box
(`ActiveCameraEnv.SCENE_BOUNDS` around the grid centre), a quaternion of non-zero norm (normalised here) and
gripper_open in [0, 1]. Anything else is a ValueError that says what was expected.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch

from .viewpoints import ViewpointGrid

FLAT_ACTION: tuple[str, ...] = ("x", "y", "z", "qw", "qx", "qy", "qz", "gripper_open", "theta", "phi")
"""Both phases' actions as one flat row of 10 (`ota_skill.evaluation.recording.PhaseActions`, the demo exports, the
submission adapter): the Dict action space flattened as gymnasium flattens it, its keys sorted (``pose`` then
``view``), which is the order ManiSkill's ``FlattenActionSpaceWrapper`` (so ``replay_trajectory``) reads a row in."""
FLAT_POSE, FLAT_VIEW = slice(0, 8), slice(8, 10)
"""Where the act phase's ``pose`` and the observe phase's ``view`` lie in a `FLAT_ACTION` row."""


def parse_action(action, observe: bool, num_envs: int, device, grid: ViewpointGrid, scene_bounds) -> torch.Tensor:
    """The action of the phase the env is in (`observe`, else act) as a validated (num_envs, D) tensor: a dict's
    entry of that phase or an array, one row per env (a single row may drop the env axis)."""
    key, width = ("view", 2) if observe else ("pose", 8)
    phase = "observe" if observe else "act"
    if isinstance(action, dict):
        if key not in action:
            raise ValueError(f"the env is in the {phase} phase and expects "
                             f"action[{key!r}]; got keys {sorted(action)}")
        action = action[key]
    a = torch.as_tensor(np.asarray(action) if not torch.is_tensor(action) else action,
                        dtype=torch.float32, device=device)
    if a.ndim == 1:
        a = a[None]
    if a.shape != (num_envs, width):
        raise ValueError(f"the {phase} phase expects a {key} action of shape "
                         f"({num_envs}, {width}), got {tuple(a.shape)}")
    if not torch.isfinite(a).all():
        raise ValueError(f"{key} action contains NaN or inf: {a.tolist()}")
    if key == "view":
        grid.validate(a)
        return a
    lo, hi = torch.tensor(scene_bounds, device=device).view(2, 3)
    centre = torch.tensor(grid.centre, device=device)
    outside = ((a[:, :3] < lo + centre) | (a[:, :3] > hi + centre)).any(-1)
    if outside.any():
        raise ValueError(f"gripper target {a[outside, :3].tolist()} lies outside the workspace "
                         f"{scene_bounds} (m, around {grid.centre})")
    norm = a[:, 3:7].norm(dim=-1, keepdim=True)
    if (norm < 1e-6).any():
        raise ValueError("gripper target quaternion has zero norm")
    if ((a[:, 7] < 0) | (a[:, 7] > 1)).any():
        raise ValueError(f"gripper_open must lie in [0, 1], got {a[:, 7].tolist()}")
    return torch.cat([a[:, :3], a[:, 3:7] / norm, a[:, 7:]], dim=-1)


def action_spaces(grid: ViewpointGrid, scene_bounds, num_envs: int) -> tuple[gym.spaces.Dict, gym.spaces.Dict]:
    """The (single, batched) Dict action spaces: 'view' (theta, phi) in radians, 'pose' [xyz, wxyz, gripper_open]."""
    b = grid.bounds.numpy()
    lo, hi = np.array(scene_bounds, dtype=np.float32).reshape(2, 3) + np.array(grid.centre)
    pose_lo = np.concatenate([lo, -np.ones(4), [0.0]]).astype(np.float32)
    pose_hi = np.concatenate([hi, np.ones(4), [1.0]]).astype(np.float32)
    single = gym.spaces.Dict({
        "view": gym.spaces.Box(b[0].astype(np.float32), b[1].astype(np.float32)),
        "pose": gym.spaces.Box(pose_lo, pose_hi)})
    n = num_envs
    batched = gym.spaces.Dict({
        "view": gym.spaces.Box(np.tile(b[0], (n, 1)).astype(np.float32), np.tile(b[1], (n, 1)).astype(np.float32)),
        "pose": gym.spaces.Box(np.tile(pose_lo, (n, 1)), np.tile(pose_hi, (n, 1)))})
    return single, batched
