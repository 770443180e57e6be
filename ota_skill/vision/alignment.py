"""Viewpoint-centric alignment (paper Sec. IV.B, docs/method.md section 4).

The aligned frame {L} is the world frame rotated about the world z axis through a centre c
by the camera azimuth phi: p_L = c + Rz(-phi) (p_W - c). A camera at azimuth phi around c
therefore sits at azimuth 0 in {L}. Heights are unchanged. Quaternions are SAPIEN's wxyz.
"""
from __future__ import annotations

import math

import torch


def wrap_angle(angle: torch.Tensor) -> torch.Tensor:
    """Wrap angles (rad) into [-pi, pi)."""
    return torch.remainder(angle + math.pi, 2 * math.pi) - math.pi


def _rotate_z(points: torch.Tensor, centre: torch.Tensor, angle: torch.Tensor,
              row: torch.Tensor | None = None) -> torch.Tensor:
    """Rotate (N, ..., 3) points by angle (N,) rad about the world z axis through centre (N, 3); with `row` (M,),
    flat points (M, 3), point m by angle[row[m]] about centre[row[m]]."""
    c, s = torch.cos(angle), torch.sin(angle)
    if row is not None:
        c, s, centre = c[row], s[row], centre[row]
    n = points.shape[0]
    shape = (n,) + (1,) * (points.dim() - 2)
    c, s = c.reshape(shape).to(points.dtype), s.reshape(shape).to(points.dtype)
    o = centre.reshape(shape + (3,)).to(points.dtype)
    d = points - o
    x = c * d[..., 0] - s * d[..., 1]
    y = s * d[..., 0] + c * d[..., 1]
    return o + torch.stack([x, y, d[..., 2]], dim=-1)


def _quat_z_mul(angle: torch.Tensor, quat: torch.Tensor) -> torch.Tensor:
    """Left-multiply (N, 4) wxyz quaternions by the rotation of angle (N,) rad about world z."""
    c, s = torch.cos(angle / 2).to(quat.dtype), torch.sin(angle / 2).to(quat.dtype)
    w, x, y, z = quat.unbind(-1)
    return torch.stack([c * w - s * z, c * x - s * y, c * y + s * x, c * z + s * w], dim=-1)


def align_points(points: torch.Tensor, centre: torch.Tensor, phi: torch.Tensor,
                 row: torch.Tensor | None = None) -> torch.Tensor:
    """World points (N, ..., 3) -> aligned frame of a camera at azimuth phi (N,) rad around centre (N, 3); with
    `row` (M,), flat points (M, 3), point m in the frame of row[m]."""
    return _rotate_z(points, centre, -phi, row)


def unalign_points(points: torch.Tensor, centre: torch.Tensor, phi: torch.Tensor) -> torch.Tensor:
    """Aligned-frame points (N, ..., 3) -> world frame; inverse of `align_points`."""
    return _rotate_z(points, centre, phi)


def align_pose(
    position: torch.Tensor, quat: torch.Tensor, centre: torch.Tensor, phi: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """World pose (position (N, 3), wxyz quat (N, 4)) -> aligned frame of a camera at azimuth phi (N,)."""
    return _rotate_z(position, centre, -phi), _quat_z_mul(-phi, quat)


def unalign_pose(
    position: torch.Tensor, quat: torch.Tensor, centre: torch.Tensor, phi: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Aligned-frame pose (position (N, 3), wxyz quat (N, 4)) -> world frame; inverse of `align_pose`."""
    return _rotate_z(position, centre, phi), _quat_z_mul(phi, quat)
