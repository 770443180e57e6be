"""RGB-D camera images -> world-frame point clouds (batched over a leading env axis N).

Conventions follow ManiSkill's sensor output: ``depth`` is int16 millimetres of shape
(N, H, W, 1) with 0 marking invalid pixels; ``intrinsic_cv`` is (N, 3, 3) and
``extrinsic_cv`` is the (N, 3, 4) world->camera transform in the OpenCV camera convention
(z forward, x right, y down). Pixel (u = column, v = row) is sampled at its centre.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence

import torch

DEPTH_SCALE = 1000.0
"""ManiSkill depth units per metre (depth images are int16 millimetres)."""


def pixel_rays(intrinsic_cv: torch.Tensor, height: int, width: int, stride: int = 1) -> torch.Tensor:
    """Camera-frame ray per pixel centre, scaled to unit z: (N, H'*W', 3) for every `stride`-th pixel."""
    k = intrinsic_cv.float()
    device = k.device
    u = torch.arange(0, width, stride, device=device, dtype=torch.float32) + 0.5
    v = torch.arange(0, height, stride, device=device, dtype=torch.float32) + 0.5
    vv, uu = torch.meshgrid(v, u, indexing="ij")
    fx, fy = k[:, 0, 0, None], k[:, 1, 1, None]
    cx, cy = k[:, 0, 2, None], k[:, 1, 2, None]
    x = (uu.reshape(1, -1) - cx) / fx
    y = (vv.reshape(1, -1) - cy) / fy
    return torch.stack([x, y, torch.ones_like(x)], dim=-1)


def camera_to_world(points_cam: torch.Tensor, extrinsic_cv: torch.Tensor) -> torch.Tensor:
    """Map (N, P, 3) camera-frame points to the world with the inverse of the (N, 3, 4) world->camera extrinsic."""
    e = extrinsic_cv.float()
    rot, trans = e[:, :, :3], e[:, :, 3]
    # X_cam = R X_w + t  =>  X_w = R^T (X_cam - t); row-vector form: (X_cam - t) @ R.
    return (points_cam - trans[:, None, :]) @ rot


def camera_centre(extrinsic_cv: torch.Tensor) -> torch.Tensor:
    """World position (N, 3) of the camera whose (N, 3, 4) world->camera extrinsic is given."""
    e = extrinsic_cv.float()
    rot, trans = e[:, :, :3], e[:, :, 3]
    return -(trans[:, None, :] @ rot)[:, 0]


def depth_to_points(
    depth: torch.Tensor, intrinsic_cv: torch.Tensor, extrinsic_cv: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Back-project (N, H, W, 1) mm depth to world points (N, H*W, 3) float32 and a validity mask (N, H*W)."""
    assert depth.dim() == 4 and depth.shape[-1] == 1, f"depth must be (N, H, W, 1), got {tuple(depth.shape)}"
    n, h, w, _ = depth.shape
    z = depth.reshape(n, h * w, 1).float() / DEPTH_SCALE
    points_cam = pixel_rays(intrinsic_cv, h, w) * z
    return camera_to_world(points_cam, extrinsic_cv), depth.reshape(n, h * w) > 0


def flatten_rgb(rgb: torch.Tensor) -> torch.Tensor:
    """Flatten an (N, H, W, 3) image to per-pixel colours (N, H*W, 3), keeping its dtype."""
    assert rgb.dim() == 4 and rgb.shape[-1] == 3, f"rgb must be (N, H, W, 3), got {tuple(rgb.shape)}"
    return rgb.reshape(rgb.shape[0], -1, 3)


def obs_point_cloud(
    obs: Mapping, cameras: Sequence[str]
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """World point cloud of the named cameras of a ManiSkill rgbd obs: points (N,P,3), rgb (N,P,3), valid (N,P)."""
    assert len(cameras) > 0, "need at least one camera name"
    missing = [c for c in cameras if c not in obs["sensor_data"]]
    assert not missing, f"cameras {missing} not in obs['sensor_data'] (have {sorted(obs['sensor_data'])})"
    points, colours, valid = [], [], []
    for cam in cameras:
        data, param = obs["sensor_data"][cam], obs["sensor_param"][cam]
        p, m = depth_to_points(data["depth"], param["intrinsic_cv"], param["extrinsic_cv"])
        points.append(p)
        colours.append(flatten_rgb(data["rgb"]))
        valid.append(m)
    return torch.cat(points, 1), torch.cat(colours, 1), torch.cat(valid, 1)
