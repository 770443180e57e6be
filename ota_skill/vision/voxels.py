"""Point clouds -> the 10-channel voxel grid of C2FARM / OTA (docs/method.md sections 5 and 10).

Channels, in order: mean xyz of the voxel's points (3, metres), mean rgb scaled to [-1, 1] (3),
voxel index / size along grid axes 0, 1, 2 (3), occupancy = 1 where the voxel holds a point (1).
Grid axes are (x, y, z). Bounds are (N, 6) tensors [xmin, ymin, zmin, xmax, ymax, zmax], or (6,)
broadcast to every env; a point is inside when min <= p < max on every axis.
"""
from __future__ import annotations

import torch

from ota_skill.vision.alignment import align_points, unalign_points

VOXEL_SIZE = 16
"""Voxels per axis of both Q-attention layers (NBV and NBP)."""
NBP_CROP_HALF_EXTENT = 0.15
"""Half side (m) of the NBP crop around the chosen NBV voxel centre (`bounds_offset`, a 0.3 m cube)."""
VOXEL_CHANNELS = 10
"""Feature channels per voxel: xyz (3) + rgb (3) + index (3) + occupancy (1)."""


def expand_bounds(bounds: torch.Tensor | list[float], n: int, device: torch.device | None = None) -> torch.Tensor:
    """Return bounds as an (n, 6) float32 tensor, broadcasting a (6,) input."""
    b = torch.as_tensor(bounds, dtype=torch.float32, device=device)
    assert b.shape in ((6,), (n, 6), (1, 6)), f"bounds must be (6,) or ({n}, 6), got {tuple(b.shape)}"
    b = b.reshape(-1, 6).expand(n, 6)
    assert bool((b[:, 3:] > b[:, :3]).all()), "bounds need max > min on every axis"
    return b


def in_bounds(points: torch.Tensor, bounds: torch.Tensor) -> torch.Tensor:
    """Mask (N, P) of the (N, P, 3) points that lie inside the bounds (min <= p < max)."""
    b = expand_bounds(bounds, points.shape[0], points.device)
    lo, hi = b[:, None, :3], b[:, None, 3:]
    return ((points >= lo) & (points < hi)).all(-1)


def point_to_voxel_index(points: torch.Tensor, bounds: torch.Tensor, size: int = VOXEL_SIZE) -> torch.Tensor:
    """Integer voxel index (N, P, 3) of (N, P, 3) points, clamped into [0, size - 1]."""
    b = expand_bounds(bounds, points.shape[0], points.device)
    lo, res = b[:, None, :3], (b[:, None, 3:] - b[:, None, :3]) / size
    idx = torch.floor((points - lo) / res).clamp(0, size - 1)
    return torch.nan_to_num(idx, nan=0.0).long()


def flat_voxel_index(index: torch.Tensor, size: int) -> torch.Tensor:
    """Row-major position (N, P) of voxel index (N, P, 3) in a flattened (N, size, size, size) batch of grids."""
    env = torch.arange(index.shape[0], device=index.device)[:, None]
    return ((env * size + index[..., 0]) * size + index[..., 1]) * size + index[..., 2]


def voxel_centre(bounds: torch.Tensor, index: torch.Tensor, size: int = VOXEL_SIZE) -> torch.Tensor:
    """World centre (N, ..., 3) of the integer voxel index (N, ..., 3) in a grid of `size` per axis."""
    b = expand_bounds(bounds, index.shape[0], index.device)
    shape = (index.shape[0],) + (1,) * (index.dim() - 2) + (3,)
    lo, res = b[:, :3].reshape(shape), ((b[:, 3:] - b[:, :3]) / size).reshape(shape)
    return lo + (index.float() + 0.5) * res


def grid_index(size: int, device: torch.device | None = None) -> torch.Tensor:
    """Integer index (1, size, size, size, 3) of every voxel; entry [0, i, j, k] is (i, j, k)."""
    r = torch.arange(size, device=device)
    return torch.stack(torch.meshgrid(r, r, r, indexing="ij"), dim=-1)[None]


def voxel_centres(bounds: torch.Tensor, size: int, n: int, device: torch.device | None = None) -> torch.Tensor:
    """Centres (n, size, size, size, 3) of every voxel of the grid over the bounds."""
    return voxel_centre(bounds, grid_index(size, device).expand(n, -1, -1, -1, -1), size)


def crop_bounds(centre: torch.Tensor, half_extent: float = NBP_CROP_HALF_EXTENT) -> torch.Tensor:
    """Cube bounds (N, 6) of side 2 * half_extent (m) around the (N, 3) centres."""
    c = centre.float()
    return torch.cat([c - half_extent, c + half_extent], dim=-1)


def voxelize(
    points: torch.Tensor,
    rgb: torch.Tensor,
    valid: torch.Tensor,
    bounds: torch.Tensor,
    size: int = VOXEL_SIZE,
) -> torch.Tensor:
    """Voxel grid (N, 10, size, size, size) of (N, P, 3) points with 0-255 rgb (N, P, 3); drops invalid/outside ones."""
    n, p, _ = points.shape
    assert rgb.shape == (n, p, 3) and valid.shape == (n, p), "points, rgb and valid must agree on (N, P)"
    row, col = valid.nonzero(as_tuple=True)
    return voxelize_rows(row, points[row, col], rgb[row, col], expand_bounds(bounds, n, points.device), size)


def aligned_voxelize(points: torch.Tensor, rgb: torch.Tensor, valid: torch.Tensor, bounds: torch.Tensor,
                     centre: torch.Tensor, phi: torch.Tensor, size: int = VOXEL_SIZE) -> torch.Tensor:
    """`voxelize` of world points (N, P, 3) seen in the frame aligned to camera azimuth phi (N,) about centre (N, 3)
    (`alignment.align_points`), the bounds (N, 6) given in that frame.

    Only the points within the bounds' circumscribed sphere (plus 1 mm) are aligned and voxelised: a rotation
    keeps distances, so none outside it can fall inside the bounds, and the grid is what aligning every point
    gives, bit for bit (an NBP crop keeps a few percent of a view's points).
    """
    n = points.shape[0]
    b = expand_bounds(bounds, n, points.device)
    middle, radius = (b[:, :3] + b[:, 3:]) / 2, (b[:, 3:] - b[:, :3]).norm(dim=-1) / 2 + 1e-3
    near = ((points - unalign_points(middle, centre, phi)[:, None]).square().sum(-1) <= radius[:, None] ** 2) & valid
    row, col = near.nonzero(as_tuple=True)
    aligned = align_points(points[row, col], centre, phi, row)
    return voxelize_rows(row, aligned, rgb[row, col], b, size)


def voxelize_rows(row: torch.Tensor, points: torch.Tensor, rgb: torch.Tensor, bounds: torch.Tensor,
                  size: int = VOXEL_SIZE) -> torch.Tensor:
    """Voxel grids (N, 10, size, size, size) of a flat list of points (M, 3) with rgb (M, 3), each of grid row (M,)
    (ascending); bounds (N, 6). Points outside their grid's bounds are dropped; only the kept ones are indexed and
    summed, in their order, so a voxel's sums add the same values in the same order as `voxelize` over all."""
    n = bounds.shape[0]
    pts = points.float()
    inside = in_bounds(pts[:, None], bounds[row])[:, 0]
    row, pts, rgb = row[inside], pts[inside], rgb[inside]
    index = point_to_voxel_index(pts[:, None], bounds[row], size)[:, 0]
    flat = ((row * size + index[:, 0]) * size + index[:, 1]) * size + index[:, 2]
    values = torch.cat([pts, rgb.float() / 127.5 - 1.0, torch.ones_like(pts[:, :1])], dim=-1)
    sums = torch.zeros(n * size**3, 7, device=pts.device).index_add_(0, flat, values)
    sums = sums.reshape(n, size, size, size, 7)
    count = sums[..., 6:]
    means = sums[..., :6] / count.clamp(min=1.0)
    grid_idx = (grid_index(size, pts.device).float() / size).expand(n, -1, -1, -1, -1)
    grid = torch.cat([means, grid_idx, (count > 0).float()], dim=-1)
    return grid.permute(0, 4, 1, 2, 3).contiguous()
