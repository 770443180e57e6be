"""Pose maths shared by the environment and the tasks (batched torch, quaternions wxyz): rotations,
frames (a task object's pose as the frame its geometry, spawn boxes and success regions are
written in) and region checks."""

from __future__ import annotations

import torch
from mani_skill.utils.geometry.rotation_conversions import matrix_to_quaternion, quaternion_apply
from mani_skill.utils.structs.pose import Pose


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


def to_world(frame: Pose, local) -> torch.Tensor:
    """Points given in a frame (N, 3), or one (3,) for all, -> world (N, 3)."""
    local = torch.as_tensor(local, dtype=torch.float32, device=frame.p.device)
    return frame.p + rotate(frame.q, local)


def to_local(frame: Pose, world: torch.Tensor) -> torch.Tensor:
    """World points (N, 3) -> the frame's coordinates (N, 3)."""
    inverse = frame.q * torch.tensor([1.0, -1.0, -1.0, -1.0], device=world.device)
    return rotate(inverse, world - frame.p)


def shifted(frame: Pose, local) -> Pose:
    """The frame moved to a point given in its own coordinates (N, 3) or (3,), its axes kept, (N,)."""
    return Pose.create_from_pq(to_world(frame, local), frame.q)


def in_bounds(points: torch.Tensor, bounds) -> torch.Tensor:
    """Whether points (N, 3) lie in an axis-aligned box given as (low, high), (N,) bool (faces included)."""
    low, high = (torch.as_tensor(v, dtype=points.dtype, device=points.device) for v in bounds)
    return ((points >= low) & (points <= high)).all(dim=-1)


def in_box(points: torch.Tensor, region) -> torch.Tensor:
    """Whether points (N, 3) lie in an axis-aligned box given as (centre, half sizes), (N,) bool (faces included)."""
    centre, half = (torch.as_tensor(v, dtype=points.dtype, device=points.device) for v in region)
    return ((points - centre).abs() <= half).all(dim=-1)
