"""Per-view ray-cast occupancy, ROI entropy and information gain (docs/method.md section 8; paper Eq. 6).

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
from ota_skill.vision.voxels import expand_bounds, voxel_centres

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
    within: torch.Tensor | None = None,
) -> torch.Tensor:
    """Log-odds grid (N, R, R, R), axes (x, y, z), of one (N, H, W, 1) mm depth view over the bounds.

    With `within` (N, 6) boxes, only the samples of rays crossing a box are cast (plus one sample on
    each side): voxels lying wholly inside the box get exactly the full grid's values, the rest of the
    grid is partial. That is how one ROI's entropy is measured at the released resolution cheaply.
    """
    assert depth.dim() == 4 and depth.shape[-1] == 1, f"depth must be (N, H, W, 1), got {tuple(depth.shape)}"
    n, h, w, _ = depth.shape
    res, s = cfg.resolution, cfg.samples
    d = depth[:, :: cfg.stride, :: cfg.stride, 0].reshape(n, -1).float() / DEPTH_SCALE
    hit = d > 0
    z_end = torch.where(hit, d, torch.full_like(d, cfg.far))
    # Camera-frame rays have unit z, so ray @ R is the world step per metre of camera depth.
    dirs = pixel_rays(intrinsic_cv, h, w, cfg.stride) @ extrinsic_cv[:, :, :3].float()
    origin = camera_centre(extrinsic_cv)[:, None, :].expand_as(dirs)
    env = torch.arange(n, device=d.device)[:, None].expand_as(d)
    if within is None:
        k = torch.arange(1, s + 1, device=d.device).expand(*d.shape, s)
        valid = torch.ones(k.shape, dtype=torch.bool, device=d.device)
    else:
        first, last = _samples_in_box(origin, dirs, z_end, expand_bounds(within, n, d.device), s)
        rays = last >= first
        env, hit, z_end, dirs, origin, first, last = (t[rays] for t in (env, hit, z_end, dirs, origin, first, last))
        span = int((last - first).max()) + 1 if len(first) else 0
        k = first[:, None] + torch.arange(span, device=d.device)
        valid = k <= last[:, None]
    # Sample k (1..s) lies at camera depth z_end * k / s, as the released code's evenly spaced samples.
    steps = z_end[..., None] * (k.float() / s)
    points = origin[..., None, :] + steps[..., None] * dirs[..., None, :]
    is_hit = hit[..., None] & (k > s - cfg.hit_samples)
    box = expand_bounds(bounds, n, d.device)[env]
    lo, hi = box[..., None, :3], box[..., None, 3:]
    inside = valid & ((points >= lo) & (points < hi)).all(-1)
    update = torch.where(inside, torch.where(is_hit, cfg.l_hit, cfg.l_free), 0.0)
    index = torch.nan_to_num(torch.floor((points - lo) / ((hi - lo) / res)).clamp(0, res - 1), nan=0.0).long()
    flat = ((env[..., None] * res + index[..., 0]) * res + index[..., 1]) * res + index[..., 2]
    grid = torch.zeros(n * res**3, device=d.device).index_add_(0, flat.reshape(-1), update.reshape(-1))
    return grid.reshape(n, res, res, res)


def _samples_in_box(origin: torch.Tensor, dirs: torch.Tensor, z_end: torch.Tensor, box: torch.Tensor,
                    samples: int) -> tuple[torch.Tensor, torch.Tensor]:
    """First and last sample numbers (1..samples) of each ray (N, R) near its stretch inside box (N, 6)."""
    lo, hi = box[:, None, :3], box[:, None, 3:]
    with torch.no_grad():
        inv = 1.0 / torch.where(dirs.abs() < 1e-9, torch.full_like(dirs, 1e-9), dirs)
        t0, t1 = (lo - origin) * inv, (hi - origin) * inv
        enter = torch.minimum(t0, t1).amax(-1).clamp(min=0.0)
        leave = torch.maximum(t0, t1).amin(-1)
        spacing = z_end / samples
        first = torch.floor(enter / spacing).long().clamp(1, samples)
        last = (torch.ceil(leave / spacing).long() + 1).clamp(max=samples)
        last = torch.where(leave > enter, last, torch.zeros_like(last))
    return first, last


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


def view_roi_entropy(
    depth: torch.Tensor,
    intrinsic_cv: torch.Tensor,
    extrinsic_cv: torch.Tensor,
    bounds: torch.Tensor,
    roi_centre: torch.Tensor,
    cfg: OccupancyConfig = OccupancyConfig(),
    roi_size: float = ROI_SIZE,
) -> torch.Tensor:
    """Mean voxel entropy (N,) of the ROI cube of one view's grid, casting only the rays that cross it.

    Equal to ``roi_entropy(ray_occupancy(...), ...)``: the cast box is the cube grown by one voxel,
    so every voxel whose centre lies in the cube is complete.
    """
    voxel = (expand_bounds(bounds, roi_centre.shape[0], roi_centre.device)[:, 3:]
             - expand_bounds(bounds, roi_centre.shape[0], roi_centre.device)[:, :3]) / cfg.resolution
    half = roi_size / 2 + voxel
    box = torch.cat([roi_centre - half, roi_centre + half], dim=-1)
    grid = ray_occupancy(depth, intrinsic_cv, extrinsic_cv, bounds, cfg, within=box)
    return roi_entropy(grid, bounds, roi_centre, roi_size)


def information_gain(entropy_before: torch.Tensor, entropy_after: torch.Tensor) -> torch.Tensor:
    """Entropy reduction (N,) from one view to the next: before - after (positive when the new view is more certain)."""
    return entropy_before - entropy_after
