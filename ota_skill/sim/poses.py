"""Pose maths shared by the environment and the tasks (batched torch, quaternions wxyz)."""

from __future__ import annotations

import torch
from mani_skill.utils.geometry.rotation_conversions import matrix_to_quaternion, quaternion_apply


def yaw_quat(yaw: torch.Tensor) -> torch.Tensor:
    """Rotation about world z by yaw (N,) radians -> (N, 4) wxyz."""
    half = yaw / 2
    zero = torch.zeros_like(half)
    return torch.stack([torch.cos(half), zero, zero, torch.sin(half)], dim=-1)


def rotate(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Rotate vectors v (N, 3) (or one (3,) for all) by quaternions q (N, 4)."""
    return quaternion_apply(q, v.expand(len(q), 3).to(q))


def tool_quat(approach: torch.Tensor, closing: torch.Tensor) -> torch.Tensor:
    """Orientation of the Panda tool frame (z: approach, y: finger closing axis), (N, 3) each -> (N, 4)."""
    z = approach / approach.norm(dim=-1, keepdim=True)
    y = closing - (closing * z).sum(-1, keepdim=True) * z
    y = y / y.norm(dim=-1, keepdim=True)
    x = torch.cross(y, z, dim=-1)
    return matrix_to_quaternion(torch.stack([x, y, z], dim=-1))


def pose7(p: torch.Tensor, q: torch.Tensor) -> torch.Tensor:
    """Concatenate positions (N, 3) and quaternions (N, 4) into poses (N, 7)."""
    return torch.cat([p, q], dim=-1)
