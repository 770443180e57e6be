"""Per-view ray-cast occupancy, ROI entropy and information gain (ota_method.md section 8; paper Eq. 6).

Each view gets a fresh log-odds grid over the given bounds (prior 0, p = 0.5). One ray per
pixel (every `stride`-th pixel) is sampled at `samples` evenly spaced camera depths from the
camera to the hit depth; a pixel with invalid depth (0) is traced to `far` and all its samples
are free. Free samples add `l_free`, the last `hit_samples` samples of a hitting ray add `l_hit`
instead, and a voxel sums the updates of every sample that falls in it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from ota_skill.vision.pointcloud import DEPTH_SCALE, camera_centre, pixel_rays
from ota_skill.vision.voxels import flat_voxel_index, in_bounds, point_to_voxel_index, voxel_centres

ROI_SIZE = 0.25
"""Side (m) of the ROI cube whose mean voxel entropy drives the entropy-reduction reward."""


@dataclass(frozen=True)
class OccupancyConfig:
    """Ray-cast occupancy grid of one view (defaults: the released OTA code)."""

    resolution: int = 50
    """Voxels per axis over the bounds (count); 50 over the 1 m scene gives 2 cm voxels."""
    samples: int = 128
    """Sample points per ray, evenly spaced in camera depth from the camera to the hit (count)."""
    hit_samples: int = 2
    """Last samples of a hitting ray that count as occupied (count)."""
    l_free: float = -1.99
    """Log-odds added per free sample (dimensionless; p = 0.12)."""
    l_hit: float = 2.2
    """Log-odds added per hit sample (dimensionless; p = 0.90)."""
    far: float = 3.5
    """Camera depth (m) a ray with invalid depth is traced to (the camera's far plane)."""
    stride: int = 1
    """Cast a ray at every `stride`-th pixel along rows and columns (pixels)."""

    def __post_init__(self) -> None:
        assert self.resolution >= 1, f"resolution must be >= 1, got {self.resolution}"
        assert 1 <= self.hit_samples <= self.samples, f"need 1 <= hit_samples <= samples, got {self}"
        assert self.far > 0 and self.stride >= 1, f"far must be > 0 and stride >= 1, got {self}"


def ray_occupancy(
    depth: torch.Tensor,
    intrinsic_cv: torch.Tensor,
    extrinsic_cv: torch.Tensor,
    bounds: torch.Tensor,
    cfg: OccupancyConfig = OccupancyConfig(),
) -> torch.Tensor:
    """Log-odds grid (N, R, R, R), axes (x, y, z), of one (N, H, W, 1) mm depth view over the bounds."""
    assert depth.dim() == 4 and depth.shape[-1] == 1, f"depth must be (N, H, W, 1), got {tuple(depth.shape)}"
    n, h, w, _ = depth.shape
    res, s = cfg.resolution, cfg.samples
    d = depth[:, :: cfg.stride, :: cfg.stride, 0].reshape(n, -1).float() / DEPTH_SCALE
    hit = d > 0
    z_end = torch.where(hit, d, torch.full_like(d, cfg.far))
    # Camera-frame rays have unit z, so ray @ R is the world step per metre of camera depth.
    dirs = pixel_rays(intrinsic_cv, h, w, cfg.stride) @ extrinsic_cv[:, :, :3].float()
    frac = torch.arange(1, s + 1, device=d.device, dtype=torch.float32) / s
    steps = z_end[:, :, None, None] * frac[None, None, :, None]
    points = (camera_centre(extrinsic_cv)[:, None, None, :] + steps * dirs[:, :, None, :]).reshape(n, -1, 3)
    is_hit = hit[:, :, None] & (torch.arange(s, device=d.device) >= s - cfg.hit_samples)
    update = torch.where(is_hit, cfg.l_hit, cfg.l_free).reshape(n, -1)
    update = torch.where(in_bounds(points, bounds), update, torch.zeros_like(update))
    flat = flat_voxel_index(point_to_voxel_index(points, bounds, res), res)
    grid = torch.zeros(n * res**3, device=d.device).index_add_(0, flat.reshape(-1), update.reshape(-1))
    return grid.reshape(n, res, res, res)


def occupancy_probability(logodds: torch.Tensor) -> torch.Tensor:
    """Occupancy probability of log-odds values (sigmoid)."""
    return torch.sigmoid(logodds)


def binary_entropy(p: torch.Tensor) -> torch.Tensor:
    """Binary Shannon entropy in bits (1 at p = 0.5, 0 at p = 0 or 1), as the paper's log2 voxel entropy."""
    q = 1.0 - p
    return -(torch.special.xlogy(p, p) + torch.special.xlogy(q, q)) / math.log(2.0)


def roi_mask(
    bounds: torch.Tensor, roi_centre: torch.Tensor, resolution: int, roi_size: float = ROI_SIZE
) -> torch.Tensor:
    """Mask (N, R, R, R) of the voxels whose centres lie in the cube of side roi_size (m) around (N, 3) centres."""
    n = roi_centre.shape[0]
    centres = voxel_centres(bounds, resolution, n, roi_centre.device)
    offset = (centres - roi_centre[:, None, None, None, :].float()).abs()
    return (offset <= roi_size / 2).all(-1)


def roi_entropy(
    logodds: torch.Tensor, bounds: torch.Tensor, roi_centre: torch.Tensor, roi_size: float = ROI_SIZE
) -> torch.Tensor:
    """Mean voxel entropy (N,) in bits over the ROI cube of a log-odds grid; NaN if no voxel centre lies in it."""
    res = logodds.shape[1]
    assert logodds.dim() == 4 and logodds.shape[1:] == (res, res, res), "logodds must be (N, R, R, R)"
    mask = roi_mask(bounds, roi_centre, res, roi_size).float()
    entropy = binary_entropy(occupancy_probability(logodds))
    return (entropy * mask).sum((1, 2, 3)) / mask.sum((1, 2, 3))


def information_gain(entropy_before: torch.Tensor, entropy_after: torch.Tensor) -> torch.Tensor:
    """Entropy reduction (N,) from one view to the next: before - after (positive when the new view is more certain)."""
    return entropy_before - entropy_after
