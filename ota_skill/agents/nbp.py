"""The Next-Best-Pose layer (paper Sec. IV-A, Eq. 2; layer 1 of the released `QAttentionStackAgent`).

Input: the view chosen by NBV, aligned to that camera's azimuth, voxelised at 16^3 in a 0.3 m cube
(`NBP_CROP_HALF_EXTENT` = 0.15 m) centred on NBV's ROI, plus the aligned proprio vector. Output: Q over
the 16^3 gripper position, 72 bins for each extrinsic 'xyz' Euler angle and 2 gripper states
(218 head values). The discrete pose is built in the aligned frame and mapped back to the world by
the inverse alignment: action (N, 8) = [x, y, z, qw, qx, qy, qz, gripper_open].
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import torch

from ota_skill.agents.base import ActResult
from ota_skill.agents.discretise import (
    GRIPPER_STATES,
    ROTATION_RESOLUTION_DEG,
    discrete_euler_to_quaternion,
    index_to_position,
    normalise_quaternion,
    position_to_index,
    quaternion_to_discrete_euler,
    rotation_bins,
)
from ota_skill.agents.qattention import LayerAgent, QAttentionConfig, aligned_inputs
from ota_skill.sim.viewpoints import WORKSPACE_CENTRE
from ota_skill.vision.alignment import align_points, align_pose, unalign_pose
from ota_skill.vision.voxels import NBP_CROP_HALF_EXTENT, crop_bounds


@dataclass(frozen=True)
class NBPConfig:
    """NBP settings: crop size, rotation bins, alignment; the learner's hyperparameters are in `layer`."""

    crop_half_extent: float = NBP_CROP_HALF_EXTENT
    """Half side of the crop cube around the ROI (m; released `bounds_offset` 0.15)."""
    rotation_resolution_deg: float = ROTATION_RESOLUTION_DEG
    """Euler bin width (deg; 72 bins per axis at 5)."""
    align: bool = True
    """Viewpoint-centric alignment (ablation: off -> world frame)."""
    centre: tuple[float, float, float] = WORKSPACE_CENTRE
    """The point the alignment rotates about (m, world): the viewpoint grid's centre."""
    layer: QAttentionConfig = field(default_factory=QAttentionConfig)
    """Learner settings; name and head layout are set from the rotation resolution."""


class NBPAgent(LayerAgent):
    """Chooses the gripper pose and state inside the ROI crop seen from NBV's viewpoint."""

    def __init__(self, config: NBPConfig):
        self.config, self.centre, self.align = config, config.centre, config.align
        r = rotation_bins(config.rotation_resolution_deg)
        self.layer_config = replace(config.layer, name="nbp", head_bins=(r, r, r, GRIPPER_STATES),
                                    head_names=("rot_x", "rot_y", "rot_z", "gripper"))

    def bounds(self, roi: torch.Tensor, view: torch.Tensor) -> torch.Tensor:
        """Crop bounds (N, 6) in the aligned frame of view (N, 2), centred on the world ROI points (N, 3)."""
        centre, phi = self.frame(view)
        return crop_bounds(align_points(roi.to(phi.device, torch.float32), centre, phi), self.config.crop_half_extent)

    def act(self, obs: Mapping[str, torch.Tensor], deterministic: bool = True) -> ActResult:
        """obs: points, rgb, valid, proprio (N, 12), view (N, 2), roi (N, 3) world -> gripper action (N, 8)."""
        dev = self.layer.device
        centre, phi = self.frame(obs["view"])
        voxels, proprio = aligned_inputs(obs["points"].to(dev), obs["rgb"].to(dev), obs["valid"].to(dev),
                                         obs["proprio"].to(dev, torch.float32), self.bounds(obs["roi"], obs["view"]),
                                         centre, phi, self.layer_config.voxel_size,
                                         self.layer_config.proprio_quaternion)
        index, bins = self.layer.act(voxels, proprio, deterministic)
        action = self.decode(index, bins, obs["roi"], obs["view"])
        return ActResult(action, self.replay_row(voxels, proprio, index, bins))

    def decode(self, index: torch.Tensor, bins: torch.Tensor, roi: torch.Tensor, view: torch.Tensor) -> torch.Tensor:
        """Position voxel (N, 3) + bins (N, 4) (3 Euler, gripper) -> world action (N, 8)."""
        centre, phi = self.frame(view)
        position = index_to_position(index.to(phi.device), self.bounds(roi, view), self.layer_config.voxel_size)
        quat = discrete_euler_to_quaternion(bins[:, :3].to(phi.device), self.config.rotation_resolution_deg)
        position, quat = unalign_pose(position, quat, centre, phi)
        return torch.cat([position, normalise_quaternion(quat), bins[:, 3:4].to(phi.device, torch.float32)], dim=-1)

    def encode(self, action: torch.Tensor, roi: torch.Tensor, view: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """World action (N, 8) in the crop around roi (N, 3) seen from view (N, 2) -> voxel (N, 3), bins (N, 4)."""
        centre, phi = self.frame(view)
        action = action.to(phi.device, torch.float32)
        position, quat = align_pose(action[:, :3], action[:, 3:7], centre, phi)
        index = position_to_index(position, self.bounds(roi, view), self.layer_config.voxel_size)
        rot = quaternion_to_discrete_euler(quat, self.config.rotation_resolution_deg)
        return index, torch.cat([rot, (action[:, 7:8] > 0.5).long()], dim=-1)
