"""The Next-Best-View layer (paper Sec. IV-A, Eq. 1; layer 0 of the released `QAttentionStackAgent`).

Input: the active view's point cloud, aligned to the current camera azimuth (Sec. IV-B), voxelised at
16^3 over the 1 m scene grid, plus the aligned proprio vector. Output: Q over the 16^3 ROI voxel and
over the viewpoint bins, theta (absolute) and phi RELATIVE to the current camera (as the authors'
code: world phi goal = current phi + local phi, clipped to the grid). The paper's grid has 11 x 55
bins; the released config 5 x 28 (`RELEASED_GRID`). The ROI voxel centre (aligned) maps back to the
world by the inverse alignment; NBP crops around it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import torch

from ota_skill.agents.discretise import bins_to_viewpoint, index_to_position, position_to_index, viewpoint_to_bins
from ota_skill.agents.qattention import QAttentionConfig
from ota_skill.agents.scene import SceneAgent
from ota_skill.sim.viewpoints import GRIDS
from ota_skill.vision.alignment import align_points, unalign_points


@dataclass(frozen=True)
class NBVConfig:
    """NBV settings: scene grid, viewpoint grid, alignment; the learner's hyperparameters are in `layer`."""

    scene_bounds: tuple[float, float, float, float, float, float]
    """Scene grid [xmin, ymin, zmin, xmax, ymax, zmax] relative to the viewpoint centre (m): pass the env's
    `ActiveCameraEnv.SCENE_BOUNDS` (released: a 1 m cube from 0.15 m below the table top)."""
    grid: str = "paper"
    """Viewpoint grid, a key of `ota_skill.sim.viewpoints.GRIDS` (`paper` or `released`)."""
    align: bool = True
    """Viewpoint-centric alignment (ablation: off -> world frame, phi bins absolute)."""
    layer: QAttentionConfig = field(default_factory=QAttentionConfig)
    """Learner settings; name and head layout are set from the grid."""


class NBVAgent(SceneAgent):
    """Chooses an ROI voxel and the next camera viewpoint from the current view."""

    def __init__(self, config: NBVConfig):
        if config.grid not in GRIDS:
            raise ValueError(f"unknown viewpoint grid {config.grid!r}: use one of {sorted(GRIDS)}")
        self.config, self.grid = config, GRIDS[config.grid]
        self.centre, self.align = self.grid.centre, config.align
        self.layer_config = replace(config.layer, name="nbv", head_bins=(self.grid.num_theta, self.grid.num_phi),
                                    head_names=("theta", "phi"))

    def bounds(self, n: int) -> torch.Tensor:
        """Scene grid bounds (n, 6) in the aligned frame (the alignment keeps the centre fixed)."""
        centre = torch.tensor(self.centre, device=self.layer.device).repeat(2)
        return (torch.tensor(self.config.scene_bounds, device=self.layer.device) + centre).expand(n, 6)

    def decode(self, index: torch.Tensor, bins: torch.Tensor, view: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """ROI voxel (N, 3) + viewpoint bins (N, 2) -> world ROI centre (N, 3) and world goal view (N, 2) rad."""
        centre, phi = self.frame(view)
        roi = unalign_points(index_to_position(index, self.bounds(phi.shape[0]), self.layer_config.voxel_size),
                             centre, phi)
        return roi, bins_to_viewpoint(bins.to(phi.device), phi, self.grid)

    def encode(self, roi: torch.Tensor, goal: torch.Tensor, view: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """World ROI point (N, 3) + goal view (N, 2) from current view (N, 2) -> ROI voxel (N, 3), bins (N, 2)."""
        centre, phi = self.frame(view)
        local = align_points(roi.to(phi.device, torch.float32), centre, phi)
        index = position_to_index(local, self.bounds(phi.shape[0]), self.layer_config.voxel_size)
        return index, viewpoint_to_bins(goal.to(phi.device, torch.float32), phi, self.grid)
