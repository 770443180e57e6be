"""Task-agnostic auxiliary rewards (paper Sec. IV-D, Eq. 5-6; docs/method.md section 8).

* **Interaction encouragement** r_i, both layers (paper Eq. 5): +`INTERACTION_REWARD` when the ROI is
  reachable and non-empty, 0 when reachable but empty, -`INTERACTION_REWARD` when unreachable. As the
  released code, "reachable" is: the act step executed (no IK / path failure) and the achieved gripper
  position lies within `REACH_RADIUS` of the ROI centre; "non-empty" is: some voxel of the ROI cube has
  occupancy probability above `OCCUPIED_PROBABILITY` in the view the NBP acted on. A demo transition
  gets +r_i when its ROI is non-empty, else 0 (demos always reach).
* **Entropy reduction** r_e = k * dE, NBV only (paper Eq. 6): dE = E_t - E_t', the mean voxel
  occupancy entropy of the ROI cube before and after the viewpoint move, each from a fresh ray-cast
  grid of that one view (`ota_skill.vision.occupancy`).

The layer rewards are r_nbp = r_task + r_i and r_nbv = r_task + r_e + r_i; the task part is stored apart
(`qattention.TASK_REWARD`), so the functions here give only the auxiliary parts. Pure functions over a
leading batch axis.
"""

from __future__ import annotations

import torch

from ota_skill.vision.occupancy import (
    ROI_SIZE,
    OccupancyConfig,
    binary_entropy,
    occupancy_probability,
    ray_occupancy,
    roi_mask,
)

INTERACTION_REWARD = 0.02
"""Magnitude of r_i (released `reach_reward`)."""
REACH_RADIUS = 0.22
"""Achieved gripper position to ROI centre (m) within which the ROI counts as reached (released code)."""
OCCUPIED_PROBABILITY = 0.7
"""Occupancy probability above which a voxel counts as occupied for "non-empty" (released code)."""
ENTROPY_K = 1.0
"""Scale k of r_e = k * dE (paper: 1.0)."""


def roi_nonempty(logodds: torch.Tensor, bounds: torch.Tensor, roi: torch.Tensor, roi_size: float = ROI_SIZE,
                 threshold: float = OCCUPIED_PROBABILITY) -> torch.Tensor:
    """(N,) bool: some voxel of the ROI cube (side roi_size, m, around roi (N, 3)) of a log-odds grid is occupied."""
    mask = roi_mask(bounds, roi, logodds.shape[1], roi_size)
    return ((occupancy_probability(logodds) > threshold) & mask).flatten(1).any(-1)


def interaction_reward(executed: torch.Tensor, gripper_position: torch.Tensor, roi: torch.Tensor,
                       nonempty: torch.Tensor, value: float = INTERACTION_REWARD,
                       radius: float = REACH_RADIUS) -> torch.Tensor:
    """r_i (N,) of an online step: +value reachable and non-empty, 0 reachable but empty, -value unreachable.

    executed (N,) bool: the act step's path ran (not an invalid action; a blocked motion counts); gripper_position
    (N, 3): achieved gripper position (m, world); roi (N, 3): the NBV's ROI centre (m, world); nonempty (N,) bool:
    from `roi_nonempty`.
    """
    reachable = executed.bool() & ((gripper_position - roi).norm(dim=-1) <= radius)
    inside = torch.where(nonempty.bool(), value, 0.0).to(gripper_position.dtype)
    return torch.where(reachable, inside, torch.full_like(inside, -value))


def demo_interaction_reward(nonempty: torch.Tensor, value: float = INTERACTION_REWARD) -> torch.Tensor:
    """r_i (N,) of a demo transition: +value when the ROI is non-empty, else 0 (a demo always reaches)."""
    return torch.where(nonempty.bool(), value, 0.0)


def entropy_reward(entropy_before: torch.Tensor, entropy_after: torch.Tensor, k: float = ENTROPY_K) -> torch.Tensor:
    """r_e (N,) = k * (E_t - E_t'); 0 where either entropy is undefined (an ROI cube holding no voxel centre)."""
    gain = k * (entropy_before - entropy_after)
    return torch.nan_to_num(gain, nan=0.0)


def views_logodds(views: list[tuple[torch.Tensor, torch.Tensor, torch.Tensor]], bounds: torch.Tensor,
                  config: OccupancyConfig) -> torch.Tensor:
    """Log-odds grid of several cameras seen at once: the sum of their grids (independent evidence)."""
    return sum(ray_occupancy(d, k, e, bounds, config) for d, k, e in views)


# -- many ROIs per grid: box sums over a summed-volume table ------------------------------------------
def summed_volume(values: torch.Tensor) -> torch.Tensor:
    """Zero-padded 3D cumulative sums (N, R+1, R+1, R+1), float64, of grids (N, R, R, R)."""
    table = values.double().cumsum(1).cumsum(2).cumsum(3)
    return torch.nn.functional.pad(table, (1, 0, 1, 0, 1, 0))


def roi_index_range(bounds: torch.Tensor, roi: torch.Tensor, resolution: int,
                    roi_size: float = ROI_SIZE) -> tuple[torch.Tensor, torch.Tensor]:
    """Inclusive voxel index ranges (lo, hi), each (N, 3), of the voxels whose centres lie in the ROI cube
    (as `roi_mask`); an axis with lo > hi is empty. bounds (6,) or (N, 6), roi (N, 3) m."""
    b = bounds.reshape(-1, 6).to(roi.device, torch.float64).expand(roi.shape[0], 6)
    low, res = b[:, :3], (b[:, 3:] - b[:, :3]) / resolution
    r, half = roi.double(), roi_size / 2
    lo = torch.ceil((r - half - low) / res - 0.5).clamp(0, resolution - 1)
    hi = torch.floor((r + half - low) / res - 0.5).clamp(-1, resolution - 1)
    lo = torch.where((r - half - low) / res - 0.5 > resolution - 1, torch.full_like(lo, resolution), lo)
    return lo.long(), hi.long()


def box_sum(table: torch.Tensor, grid: torch.Tensor, lo: torch.Tensor, hi: torch.Tensor) -> torch.Tensor:
    """Sums (N,) over inclusive index boxes [lo, hi] (N, 3) of grids `grid` (N,) of a `summed_volume` table."""
    a, b = lo, hi + 1
    total = torch.zeros(lo.shape[0], dtype=table.dtype, device=table.device)
    for sx, x in ((1, b[:, 0]), (-1, a[:, 0])):
        for sy, y in ((1, b[:, 1]), (-1, a[:, 1])):
            for sz, z in ((1, b[:, 2]), (-1, a[:, 2])):
                total += sx * sy * sz * table[grid, x, y, z]
    empty = (hi < lo).any(-1)
    return torch.where(empty, torch.zeros_like(total), total)


class ROIStatistics:
    """ROI entropy and non-emptiness of many (grid, ROI) pairs from F log-odds grids, in O(1) per ROI.

    Gives the same values as `vision.roi_entropy` and `roi_nonempty` (voxel centres inside the cube), but
    builds each grid's summed volumes once, so the many ROIs of demo augmentation cost no grid passes.
    """

    def __init__(self, logodds: torch.Tensor, bounds: torch.Tensor, threshold: float = OCCUPIED_PROBABILITY):
        p = occupancy_probability(logodds)
        self.resolution, self.bounds = logodds.shape[1], bounds
        self.entropy = summed_volume(binary_entropy(p))
        self.occupied = summed_volume((p > threshold).float())

    def _range(self, roi: torch.Tensor, roi_size: float):
        return roi_index_range(self.bounds, roi.to(self.entropy.device), self.resolution, roi_size)

    def entropy_of(self, grid: torch.Tensor, roi: torch.Tensor, roi_size: float = ROI_SIZE) -> torch.Tensor:
        """Mean voxel entropy (N,) in the ROI cube around roi (N, 3) of grids `grid` (N,); NaN when empty."""
        lo, hi = self._range(roi, roi_size)
        count = ((hi - lo + 1).clamp(min=0)).prod(-1).double()
        return (box_sum(self.entropy, grid, lo, hi) / count).float()

    def nonempty(self, grid: torch.Tensor, roi: torch.Tensor, roi_size: float = ROI_SIZE) -> torch.Tensor:
        """(N,) bool: the ROI cube of grids `grid` (N,) holds an occupied voxel."""
        lo, hi = self._range(roi, roi_size)
        return box_sum(self.occupied, grid, lo, hi) > 0.5
