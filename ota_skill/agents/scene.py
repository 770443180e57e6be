"""Depth 0 of the stack: one interface over the 1 m scene grid, and C2F-ARM's ROI-only layer.

A `SceneAgent` voxelises the whole scene (aligned to the camera azimuth when its `align` is on), picks an
ROI voxel plus its heads' bins, and maps (ROI point, goal view) <-> (voxel, bins) with `encode` /
`decode`. `NBVAgent` (`agents.nbv`) is the active camera's: its heads are the next viewpoint. `ROIAgent`
is C2FARM's coarse depth (and the Oracle's ROI inference): no heads, the camera stays where it is.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace

import torch

from ota_skill.agents.base import ActResult
from ota_skill.agents.discretise import index_to_position, position_to_index
from ota_skill.agents.qattention import LayerAgent, QAttentionConfig, aligned_inputs


class SceneAgent(LayerAgent):
    """Depth 0: scene voxels -> ROI voxel and head bins; subclasses give `bounds`, `encode` and `decode`."""

    def bounds(self, n: int) -> torch.Tensor:
        """Scene grid bounds (n, 6), in the layer's (aligned) frame."""
        raise NotImplementedError

    def encode(self, roi: torch.Tensor, goal: torch.Tensor, view: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """World ROI point (N, 3) + goal view (N, 2) from current view (N, 2) -> ROI voxel (N, 3), bins (N, K)."""
        raise NotImplementedError

    def decode(self, index: torch.Tensor, bins: torch.Tensor, view: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """ROI voxel (N, 3) + bins (N, K) at current view (N, 2) -> world ROI centre (N, 3), goal view (N, 2)."""
        raise NotImplementedError

    def inputs(self, obs: Mapping[str, torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
        """Scene voxels (N, 10, S, S, S) and aligned proprio (N, 12) of preprocessed inputs (`Stack.inputs`)."""
        dev = self.layer.device
        centre, phi = self.frame(obs["view"])
        return aligned_inputs(obs["points"].to(dev), obs["rgb"].to(dev), obs["valid"].to(dev),
                              obs["proprio"].to(dev, torch.float32), self.bounds(phi.shape[0]), centre, phi,
                              self.layer_config.voxel_size, self.layer_config.proprio_quaternion)

    def act(self, obs: Mapping[str, torch.Tensor], deterministic: bool = True) -> ActResult:
        """obs: points (N, P, 3), rgb, valid, proprio (N, 12), view (N, 2) -> goal view (N, 2); info['roi'] (N, 3)."""
        voxels, proprio = self.inputs(obs)
        index, bins = self.layer.act(voxels, proprio, deterministic)
        roi, goal = self.decode(index, bins, obs["view"])
        return ActResult(goal, self.replay_row(voxels, proprio, index, bins), {"roi": roi})


class ROIAgent(SceneAgent):
    """C2FARM's coarse depth (and the Oracle's ROI inference): a 16^3 ROI voxel over the 1 m scene, no heads."""

    def __init__(self, scene_bounds, centre, layer: QAttentionConfig):
        self.scene_bounds, self.centre, self.align = tuple(scene_bounds), tuple(centre), False
        self.layer_config = replace(layer, name="nbv", head_bins=(), head_names=())

    def bounds(self, n: int) -> torch.Tensor:
        """Scene grid bounds (n, 6) in the world frame."""
        c = torch.tensor(self.centre, device=self.layer.device).repeat(2)
        return (torch.tensor(self.scene_bounds, device=self.layer.device) + c).expand(n, 6)

    def encode(self, roi: torch.Tensor, goal: torch.Tensor, view: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """World ROI points (N, 3) -> ROI voxel (N, 3) and no bins (N, 0); the views play no part."""
        index = position_to_index(roi.to(self.layer.device, torch.float32), self.bounds(roi.shape[0]),
                                  self.layer_config.voxel_size)
        return index, index.new_zeros(index.shape[0], 0)

    def decode(self, index: torch.Tensor, bins: torch.Tensor, view: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """ROI voxel (N, 3) -> its world centre (N, 3); the goal view is the current one (the camera stays)."""
        roi = index_to_position(index.to(self.layer.device), self.bounds(index.shape[0]), self.layer_config.voxel_size)
        return roi, view
