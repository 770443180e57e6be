"""A tiny behaviour-cloning policy for ota-skill, trained by ``train.py`` beside it on exported demos.

`Net` maps the state vector and the active camera's picture (`ota_skill.demos.export.features`) to one 10-wide action
row; `Policy` is it as a submission (`ota_skill.submissions.adapter.FlatPolicy` splits the row by phase, clips it
into the task's contract and normalises the quaternion). The normalisation statistics are buffers, so they travel
in the safetensors weights with the layers.
"""

import torch
from torch import nn

from ota_skill.demos.export.features import STATE_WIDTH
from ota_skill.sim.actions import FLAT_ACTION
from ota_skill.submissions.adapter import FlatPolicy


class Net(nn.Module):
    """State MLP + a small convolution over the picture (pooled to 32 px), then a linear head to the action row."""

    def __init__(self, width: int = 64):
        super().__init__()
        self.register_buffer("state_mean", torch.zeros(STATE_WIDTH))
        self.register_buffer("state_std", torch.ones(STATE_WIDTH))
        self.register_buffer("action_mean", torch.zeros(len(FLAT_ACTION)))
        self.register_buffer("action_std", torch.ones(len(FLAT_ACTION)))
        self.state = nn.Sequential(nn.Linear(STATE_WIDTH, width), nn.ReLU())
        self.picture = nn.Sequential(nn.AvgPool2d(4), nn.Conv2d(3, 8, 5, stride=2), nn.ReLU(),
                                     nn.AdaptiveAvgPool2d(1), nn.Flatten())
        self.head = nn.Sequential(nn.Linear(width + 8, width), nn.ReLU(), nn.Linear(width, len(FLAT_ACTION)))

    def forward(self, state: torch.Tensor, picture: torch.Tensor) -> torch.Tensor:
        """state (B, STATE_WIDTH) float32, picture (B, H, W, 3) uint8 -> action rows (B, 10)."""
        s = self.state((state - self.state_mean) / self.state_std)
        p = self.picture(picture.permute(0, 3, 1, 2).float() / 255.0)
        return self.action_mean + self.action_std * self.head(torch.cat([s, p], -1))


class Policy(FlatPolicy):
    """The trained `Net` as a submission (built by the evaluator as ``Policy(weights=..., task=...)``)."""

    def __init__(self, weights: dict, task: str):
        net = Net()
        net.load_state_dict(weights)
        super().__init__(net.eval(), task)
