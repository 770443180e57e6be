"""Continuous actions <-> the discrete indices the Q-attention heads score (docs/method.md sections 2-4, 10).

Rotations: Euler angles in the released code's convention (scipy's lowercase 'xyz', extrinsic x then
y then z, which is rotation_conversions' intrinsic 'ZYX' with the angles reversed), each shifted by
+180 deg and binned at `ROTATION_RESOLUTION_DEG` (72 bins; bin 72 wraps to 0); quaternions are
wxyz (SAPIEN) and sign-normalised to w >= 0. At gimbal lock (pitch y = +-90 deg, e.g. a horizontal
grasp) x and z are not separately defined: as scipy, z is set to 0 and x carries the whole rotation
about the locked axis (`GIMBAL_LOCK_TOLERANCE`), so one rotation always gets one label. Positions: voxel index in
given (N, 6) bounds.
Viewpoints: theta is binned absolutely on a `ViewpointGrid`; phi is binned RELATIVE to the current
camera azimuth (the authors' aligned NBV: world phi goal = current phi + local phi), clipped to the grid.
"""

from __future__ import annotations

import torch
from mani_skill.utils.geometry.rotation_conversions import (
    euler_angles_to_matrix,
    matrix_to_euler_angles,
    matrix_to_quaternion,
    quaternion_to_matrix,
)

from ota_skill.sim.viewpoints import ViewpointGrid
from ota_skill.vision.voxels import point_to_voxel_index, voxel_centre

ROTATION_RESOLUTION_DEG = 5.0
"""Euler-angle bin width (deg) of the NBP rotation heads (`rotation_resolution`)."""
GIMBAL_LOCK_TOLERANCE = 1e-4
"""|cos(pitch)| under which a rotation counts as gimbal-locked (z = 0). scipy's own test is 1e-7 rad; this
one is wider (0.006 deg) so that float32 noise never splits one horizontal grasp between x and z."""
GRIPPER_STATES = 2
"""Gripper head classes: bin 0 = closed, bin 1 = open (the action's gripper_open value)."""


def rotation_bins(resolution_deg: float = ROTATION_RESOLUTION_DEG) -> int:
    """Bins per Euler axis: 72 at 5 deg."""
    return round(360.0 / resolution_deg)


def normalise_quaternion(quat: torch.Tensor) -> torch.Tensor:
    """Unit wxyz quaternions (N, 4) with the sign flipped so that w >= 0."""
    q = quat / quat.norm(dim=-1, keepdim=True)
    return torch.where(q[..., :1] < 0, -q, q)


def signed_quaternion(quat: torch.Tensor, rule: str = "w") -> torch.Tensor:
    """Unit wxyz quaternions (N, 4), q or -q by `rule`: ``w``, w >= 0 (`normalise_quaternion`); ``largest``, the
    component largest in magnitude positive, which keeps the sign steady where w is near 0 (a tool pointing down,
    where w >= 0 sends nearly equal rotations to opposite corners of the 4-d input)."""
    if rule == "w":
        return normalise_quaternion(quat)
    if rule != "largest":
        raise ValueError(f"unknown quaternion sign rule {rule!r}: use w or largest")
    q = quat / quat.norm(dim=-1, keepdim=True)
    largest = q.gather(-1, q.abs().argmax(-1, keepdim=True))
    return torch.where(largest < 0, -q, q)


def quaternion_to_euler(quat: torch.Tensor) -> torch.Tensor:
    """wxyz quaternions (N, 4) -> extrinsic 'xyz' Euler angles (N, 3) in radians, each in [-pi, pi]
    (at gimbal lock z = 0, see the module docstring)."""
    matrix = quaternion_to_matrix(normalise_quaternion(quat.double()))
    euler = matrix_to_euler_angles(matrix, "ZYX").flip(-1)
    # R = Rz(z) Ry(y) Rx(x); with z = 0, R = Ry(y) Rx(x), whose middle row is (0, cos x, -sin x).
    locked = (1.0 - matrix[:, 2, 0].abs()) < GIMBAL_LOCK_TOLERANCE**2 / 2
    x_locked = torch.atan2(-matrix[:, 1, 2], matrix[:, 1, 1])
    euler[:, 0] = torch.where(locked, x_locked, euler[:, 0])
    euler[:, 2] = torch.where(locked, torch.zeros_like(euler[:, 2]), euler[:, 2])
    return euler


def euler_to_quaternion(euler: torch.Tensor) -> torch.Tensor:
    """Extrinsic 'xyz' Euler angles (N, 3) in radians -> wxyz quaternions (N, 4) with w >= 0."""
    matrix = euler_angles_to_matrix(euler.double().flip(-1), "ZYX")
    return normalise_quaternion(matrix_to_quaternion(matrix))


def quaternion_to_discrete_euler(quat: torch.Tensor, resolution_deg: float = ROTATION_RESOLUTION_DEG) -> torch.Tensor:
    """wxyz quaternions (N, 4) -> Euler bins (N, 3) long in [0, 360 / resolution): round((deg + 180) / res)."""
    deg = torch.rad2deg(quaternion_to_euler(quat)) + 180.0
    return torch.round(deg / resolution_deg).long() % rotation_bins(resolution_deg)


def discrete_euler_to_quaternion(bins: torch.Tensor, resolution_deg: float = ROTATION_RESOLUTION_DEG) -> torch.Tensor:
    """Euler bins (N, 3) -> float32 wxyz quaternions (N, 4), w >= 0, at the bin angles (bin * res - 180 deg)."""
    euler = torch.deg2rad(bins.double() * resolution_deg - 180.0)
    return euler_to_quaternion(euler).float()


def position_to_index(position: torch.Tensor, bounds: torch.Tensor, size: int) -> torch.Tensor:
    """Positions (N, 3) -> voxel index (N, 3) long in the grid of `size` per axis over bounds (N, 6), clamped."""
    return point_to_voxel_index(position[:, None], bounds, size)[:, 0]


def index_to_position(index: torch.Tensor, bounds: torch.Tensor, size: int) -> torch.Tensor:
    """Voxel index (N, 3) -> the voxel centre (N, 3) in the grid of `size` per axis over bounds (N, 6)."""
    return voxel_centre(bounds, index, size)


def viewpoint_to_bins(view: torch.Tensor, current_phi: torch.Tensor, grid: ViewpointGrid) -> torch.Tensor:
    """World viewpoints (N, 2) (theta, phi) rad -> bins (N, 2) (theta absolute, phi - current_phi), clamped."""
    local = torch.stack([view[:, 0], view[:, 1] - current_phi.to(view.dtype)], dim=-1)
    return grid.indices(local)


def bins_to_viewpoint(bins: torch.Tensor, current_phi: torch.Tensor, grid: ViewpointGrid) -> torch.Tensor:
    """Bins (N, 2) (theta, relative phi) -> world views (N, 2) rad: phi = current_phi + local, clipped."""
    local = grid.angles(bins[:, 0], bins[:, 1])
    world = torch.stack([local[:, 0], local[:, 1] + current_phi.to(local.dtype)], dim=-1)
    return grid.clip(world)


def normalise_viewpoint(view: torch.Tensor, grid: ViewpointGrid) -> torch.Tensor:
    """World viewpoints (N, 2) rad -> (N, 2) in [0, 1] over the grid's (theta, phi) range (the proprio entries)."""
    b = grid.bounds.to(view)
    return ((view - b[0]) / (b[1] - b[0]).clamp(min=1e-9)).clamp(0.0, 1.0)
