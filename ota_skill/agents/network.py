"""The Q-attention 3D U-Net shared by the NBV and NBP layers (paper Sec. IV-A; C2FARM's Qattention3DNet).

A voxel grid (N, C, S, S, S) and a proprioceptive vector (N, P) go in; a dense Q-map over every voxel
(N, S, S, S) and a dense head vector (N, head_dim) come out. As the released code (`stepjam/ARM:
arm/c2farm/networks.py`, `arm/network_utils.py`): Inception blocks whose 3x3 and 5x5 branches read a
`latent`-channel 1x1 bottleneck (released 32), the proprio vector encoded to `width` features and tiled
over the grid, three encoder levels (S, S/2, S/4) joined back by up blocks (inception, trilinear x2,
inception) with skip connections, replicate padding, leaky ReLU (slope 0.02) with Kaiming-uniform
weights and zero biases (Xavier on the linear outputs), no normalisation; the head reads spatial
soft-argmax (temperature 0.01) and global max features of every level through a 3-layer MLP. The
released code uses width 64; CPU-sized widths keep tests and quick runs fast.

With `voxel_head` the head also reads every level's features at one voxel (at its scale; RVT-2's and PerAct's
rotation from the action voxel's features): the chosen one when training (the replay row's action; teacher
forcing), else the Q-map's argmax, so heads are evaluated where the translation goes.
"""

from __future__ import annotations

import torch
from torch import nn

from ota_skill.agents.losses import argmax_voxel

LRELU_SLOPE = 0.02
"""Negative slope of every leaky ReLU (C2FARM)."""
SOFTMAX_TEMPERATURE = 0.01
"""Temperature of the spatial soft-argmax features (C2FARM's SpatialSoftmax3D)."""


def _block(layer: nn.Conv3d | nn.Linear, act: bool) -> nn.Sequential:
    """`layer` with the released initialisation (Kaiming-uniform before a leaky ReLU, else Xavier-uniform;
    zero bias), followed by leaky ReLU when `act`."""
    if act:
        nn.init.kaiming_uniform_(layer.weight, a=LRELU_SLOPE, nonlinearity="leaky_relu")
    else:
        nn.init.xavier_uniform_(layer.weight, gain=nn.init.calculate_gain("linear"))
    nn.init.zeros_(layer.bias)
    return nn.Sequential(layer, nn.LeakyReLU(LRELU_SLOPE)) if act else nn.Sequential(layer)


def _conv(c_in: int, c_out: int, k: int, act: bool = True) -> nn.Sequential:
    """A same-size 3D convolution (replicate padding), optionally followed by leaky ReLU."""
    return _block(nn.Conv3d(c_in, c_out, k, padding=k // 2, padding_mode="replicate" if k > 1 else "zeros"), act)


def _dense(f_in: int, f_out: int, act: bool = True) -> nn.Sequential:
    """A linear layer, optionally followed by leaky ReLU."""
    return _block(nn.Linear(f_in, f_out), act)


class Inception3D(nn.Module):
    """Parallel 1x1, 3x3 and two-3x3 (5x5 field) branches, concatenated to `c_out` channels.

    The 3x3 branches start from a `latent`-channel 1x1 bottleneck (released 32, whatever `c_out`). The
    three 1x1 convolutions that read the input (the 1x1 branch and both bottlenecks) run as one
    convolution with their outputs stacked: the same function and initial distribution, fewer kernel calls.
    """

    def __init__(self, c_in: int, c_out: int, latent: int = 32):
        super().__init__()
        if c_out % 4:
            raise ValueError(f"Inception3D needs c_out divisible by 4, got {c_out}")
        q = c_out // 4
        self.split = (2 * q, latent, latent)
        self.pointwise = _conv(c_in, sum(self.split), 1)
        self.b3 = _conv(latent, q, 3)
        self.b5 = nn.Sequential(_conv(latent, latent, 3), _conv(latent, q, 3))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(N, c_in, D, H, W) -> (N, c_out, D, H, W)."""
        y1, y3, y5 = torch.split(self.pointwise(x), self.split, dim=1)
        return torch.cat([y1, self.b3(y3), self.b5(y5)], dim=1)


def up_block(c_in: int, c_out: int, latent: int) -> nn.Sequential:
    """Inception, trilinear x2 upsampling, inception (C2FARM's Conv3DInceptionBlockUpsampleBlock)."""
    return nn.Sequential(Inception3D(c_in, c_out, latent),
                         nn.Upsample(scale_factor=2, mode="trilinear", align_corners=False),
                         Inception3D(c_out, c_out, latent))


def spatial_softargmax(x: torch.Tensor) -> torch.Tensor:
    """Expected voxel coordinate in [-1, 1] per channel under a softmax over space (temperature
    `SOFTMAX_TEMPERATURE`): (N, C, D, H, W) -> (N, 3C)."""
    n, c, d, h, w = x.shape
    prob = torch.softmax(x.reshape(n, c, -1) / SOFTMAX_TEMPERATURE, dim=-1).reshape(n, c, d, h, w)
    coords = [torch.linspace(-1.0, 1.0, s, device=x.device, dtype=x.dtype) for s in (d, h, w)]
    return torch.cat([(prob.sum(dims) * r).sum(-1) for dims, r in zip(((3, 4), (2, 4), (2, 3)), coords)], dim=1)


def _pooled(x: torch.Tensor) -> torch.Tensor:
    """Spatial soft-argmax and global max features of one level: (N, C, D, H, W) -> (N, 4C)."""
    return torch.cat([spatial_softargmax(x), x.amax(dim=(2, 3, 4))], dim=1)


class QAttentionNet(nn.Module):
    """3D U-Net Q-function: voxels (N, C, S, S, S) + proprio (N, P) -> Q-map (N, S, S, S), head (N, head_dim)."""

    def __init__(self, in_channels: int = 10, proprio_dim: int = 12, head_dim: int = 0, width: int = 64,
                 voxel_size: int = 16, dense_feats: int = 128, latent: int = 32, voxel_head: bool = False):
        super().__init__()
        if voxel_size % 4:
            raise ValueError(f"voxel_size must be divisible by 4 (two downsamplings), got {voxel_size}")
        w = width
        self.head_dim, self.voxel_head = head_dim, voxel_head
        self.inp = Inception3D(in_channels, w, latent)
        self.proprio = _dense(proprio_dim, w)
        self.down0 = Inception3D(2 * w, w, latent)
        self.down1 = Inception3D(w, 2 * w, latent)
        self.down2 = Inception3D(2 * w, 4 * w, latent)
        self.pool = nn.MaxPool3d(3, stride=2, padding=1)
        self.up2 = up_block(4 * w, w, latent)
        self.up1 = up_block(3 * w, w, latent)
        self.final = _conv(2 * w, w, 3)
        self.q_out = _conv(w, 1, 3, act=False)
        if head_dim > 0:
            feats = (4 + voxel_head) * (w + 2 * w + 4 * w + w)
            self.head = nn.Sequential(_dense(feats, dense_feats), _dense(dense_feats, dense_feats),
                                      _dense(dense_feats, head_dim, act=False))
        self.to(memory_format=torch.channels_last_3d)  # ~25% faster 3D convolutions on CPU (oneDNN)

    def forward(self, voxels: torch.Tensor, proprio: torch.Tensor,
                index: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """Q-map (N, S, S, S) over voxels and head Qs (N, head_dim) for a batch of grids and proprio vectors; with
        `voxel_head`, the heads at voxel `index` (N, 3) (None: the Q-map's argmax)."""
        n, _, d, h, w = voxels.shape
        voxels = voxels.contiguous(memory_format=torch.channels_last_3d)
        x = self.inp(voxels)
        p = self.proprio(proprio)[:, :, None, None, None].expand(-1, -1, d, h, w)
        d0 = self.down0(torch.cat([x, p], dim=1))
        d1 = self.down1(self.pool(d0))
        d2 = self.down2(self.pool(d1))
        u1 = self.up1(torch.cat([d1, self.up2(d2)], dim=1))
        f = self.final(torch.cat([d0, u1], dim=1))
        q_map = self.q_out(f)[:, 0]
        if self.head_dim == 0:
            return q_map, q_map.new_zeros(n, 0)
        feats = [_pooled(t) for t in (d0, d1, d2, f)]
        if self.voxel_head:
            at = argmax_voxel(q_map.detach()) if index is None else index
            rows = torch.arange(n, device=f.device)
            for t in (d0, d1, d2, f):
                i, j, k = (at // (d // t.shape[2])).unbind(-1)
                feats.append(t[rows, :, i, j, k])
        return q_map, self.head(torch.cat(feats, dim=1))
