"""One Q-attention layer, shared by NBV and NBP (paper Sec. IV-A; the released `QAttentionAgent`).

A `QAttentionLayer` holds an online and a target `QAttentionNet`, acts greedily over a 16^3 voxel
Q-map plus K discrete heads, and learns by 1-step double DQN from prioritised replay (`losses`):
Adam (lr 5e-4, weight decay 1e-6), gradient clipping by value (0.01), a soft target update every step
(tau 0.0025), gamma 0.99, L1 Q regulariser (1.0); rows may hold m-step returns (`returns`). Rewards: the stored task reward times 0.01 plus the
layer's auxiliary reward, unscaled, as the released code. `LayerAgent` wraps a layer in the `Agent`
interface for the NBV and NBP agents; `aligned_inputs` is their shared preprocessing.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import torch
from safetensors import safe_open
from safetensors.torch import load_file, save_file

from ota_skill.agents import losses
from ota_skill.agents.base import Agent
from ota_skill.agents.discretise import signed_quaternion
from ota_skill.agents.network import QAttentionNet
from ota_skill.agents.replay import ReplayElement
from ota_skill.agents.returns import RETURN_STEPS
from ota_skill.utils.files import atomic_path
from ota_skill.vision.alignment import align_pose
from ota_skill.vision.voxels import VOXEL_CHANNELS, VOXEL_SIZE, aligned_voxelize

PROPRIO_DIM = 12
"""Proprio entries: gripper_open, 2 finger joints, gripper xyz (3), wxyz quaternion (4), normalised (theta, phi)."""
PROPRIO_POSITION = slice(3, 6)
"""Where the gripper position sits in the proprio vector (aligned with the point cloud)."""
PROPRIO_QUAT = slice(6, 10)
"""Where the gripper quaternion sits in the proprio vector (aligned with the point cloud)."""
TASK_REWARD = ReplayElement("reward", (), np.float32)
"""The shared task reward (success stored as 100), declared once for both layers."""
SHAPE_FIELDS = ("name", "head_bins", "width", "latent", "voxel_size", "dense_feats", "voxel_head")
"""Config fields a checkpoint must match to load."""


class LayerKeys(NamedTuple):
    """The replay-row fields of one layer, named `<layer>_<field>` (e.g. `nbp_voxels`); `LayerKeys.of("nbp")`."""

    voxels: str
    """Voxel grid the layer saw (float16)."""
    proprio: str
    """Aligned proprio vector (12,)."""
    voxel_index: str
    """Chosen voxel (3,)."""
    head_bins: str
    """Chosen bin of each head (K,)."""
    aux_reward: str
    """The layer's auxiliary reward."""
    next_voxels: str
    """Voxel grid of the next state (float16)."""
    next_proprio: str
    """Proprio of the next state."""
    demo_weight: str
    """The row's weight in the layer's supervised terms (margin, cross-entropy; BC): 0 online, mean 1 over a demo's
    rows (`augment.demo_weights`)."""

    @classmethod
    def of(cls, layer: str) -> LayerKeys:
        """The keys of the layer named `layer`."""
        return cls(*(f"{layer}_{f}" for f in cls._fields))

    def row(self, **fields) -> dict:
        """Values by field name -> values by this layer's keys, e.g. ``row(voxels=v)`` -> ``{"nbp_voxels": v}``."""
        return {getattr(self, name): value for name, value in fields.items()}


@dataclass(frozen=True)
class QAttentionConfig:
    """Hyperparameters of one Q-attention layer; defaults are the released config (docs/method.md section 2)."""

    name: str = "layer"
    """Prefix of this layer's replay fields and log keys (`nbv`, `nbp`)."""
    head_bins: tuple[int, ...] = ()
    """Bins of each discrete head, in order (NBV: theta, phi; NBP: 72, 72, 72, 2)."""
    head_names: tuple[str, ...] = ()
    """One name per head, for log keys."""
    width: int = 64
    """Conv kernels of the U-Net (released 64; CPU-sized for tests and quick runs)."""
    latent: int = 32
    """1x1 bottleneck of the inception blocks' 3x3 branches (released 32)."""
    voxel_size: int = VOXEL_SIZE
    """Voxels per grid axis."""
    dense_feats: int = 128
    """Hidden units of the dense head."""
    lr: float = 5e-4
    """Adam learning rate (0 freezes the layer: the Random baseline's NBV)."""
    weight_decay: float = 1e-6
    """Adam weight decay."""
    grad_clip: float = 0.01
    """Gradient clip, by value."""
    tau: float = 0.0025
    """Soft target update rate per update."""
    gamma: float = 0.99
    """Discount per (1-step) transition."""
    l1_lambda: float = 1.0
    """Weight of the L1 penalty on Q values."""
    reward_scale: float = 0.01
    """Factor on the stored task reward (100 on success -> 1)."""
    margin_lambda: float = 0.0
    """Weight of DQfD's large-margin loss on demo rows (0: the released loss, TD + L1 only)."""
    margin: float = 0.8
    """Margin of that loss (DQfD 0.8)."""
    ce_lambda: float = 0.0
    """Weight of the cross-entropy of the Q-map and heads against the demo action on demo rows (0: released)."""
    voxel_head: bool = False
    """The heads also read the features at the chosen voxel (`network.QAttentionNet`; released: global only)."""
    explore_std: float = 1.0
    proprio_quaternion: str = "w"
    """Sign rule of the tool quaternion in the proprio input (`discretise.signed_quaternion`)."""
    """Std (voxels) of the rounded Gaussian noise on the translation index when acting non-deterministically."""

    def __post_init__(self):
        if len(self.head_bins) != len(self.head_names):
            raise ValueError(f"head_bins {self.head_bins} and head_names {self.head_names} differ in length")
        if self.width % 4 or self.width <= 0:
            raise ValueError(f"width must be a positive multiple of 4, got {self.width}")

    @property
    def keys(self) -> LayerKeys:
        """This layer's replay-row keys."""
        return LayerKeys.of(self.name)


class QAttentionLayer:
    """Online + target Q-attention nets with greedy acting and a double-DQN update."""

    def __init__(self, config: QAttentionConfig, device: torch.device | str = "cpu", training: bool = True):
        self.config, self.device, self.training = config, torch.device(device), training
        self.online = QAttentionNet(VOXEL_CHANNELS, PROPRIO_DIM, sum(config.head_bins), config.width,
                                    config.voxel_size, config.dense_feats, config.latent,
                                    config.voxel_head).to(self.device)
        self.online.requires_grad_(training)
        self.last_priorities: torch.Tensor | None = None
        if training:
            self.target = copy.deepcopy(self.online).requires_grad_(False)
            self.optimizer = torch.optim.Adam(self.online.parameters(), lr=config.lr, weight_decay=config.weight_decay)

    def scale_lr(self, factor: float) -> None:
        """Set the optimiser's learning rate to `factor` times the configured one (a schedule's step)."""
        for group in self.optimizer.param_groups:
            group["lr"] = self.config.lr * factor

    def replay_elements(self) -> list[ReplayElement]:
        """This layer's replay fields (voxels stored as float16); the shared `TASK_REWARD` is declared apart."""
        k, s = self.config.keys, self.config.voxel_size
        grid = (VOXEL_CHANNELS, s, s, s)
        return [ReplayElement(k.voxels, grid, np.float16),
                ReplayElement(k.proprio, (PROPRIO_DIM,), np.float32),
                ReplayElement(k.voxel_index, (3,), np.int64),
                ReplayElement(k.head_bins, (len(self.config.head_bins),), np.int64),
                ReplayElement(k.aux_reward, (), np.float32),
                ReplayElement(k.next_voxels, grid, np.float16),
                ReplayElement(k.next_proprio, (PROPRIO_DIM,), np.float32),
                ReplayElement(k.demo_weight, (), np.float32)]

    @torch.no_grad()
    def act(self, voxels: torch.Tensor, proprio: torch.Tensor,
            deterministic: bool = True) -> tuple[torch.Tensor, torch.Tensor]:
        """Voxel index (N, 3) and head bins (N, K) for voxels (N, 10, S, S, S) and proprio (N, 12)."""
        q_map, head_q = self.online(voxels.to(self.device, torch.float32), proprio.to(self.device, torch.float32))
        index, bins = losses.argmax_voxel(q_map), losses.argmax_heads(head_q, self.config.head_bins)
        if not deterministic:
            noise = torch.randn(index.shape, device=index.device) * self.config.explore_std
            index = (index + noise.round().long()).clamp(0, self.config.voxel_size - 1)
        return index, bins

    def update(self, batch: Mapping[str, torch.Tensor]) -> dict[str, float]:
        """One double-DQN step on a replay batch; keeps `last_priorities` (N,) for the buffer; returns log scalars."""
        if not self.training:
            raise RuntimeError(f"layer {self.config.name!r} was built with training=False: it has no target net")
        c, n, keys = self.config, self.config.name, self.config.keys

        def get(key: str, dtype: torch.dtype = torch.float32) -> torch.Tensor:
            return batch[key].to(self.device, dtype, non_blocking=True)

        voxels, proprio = get(keys.voxels), get(keys.proprio)
        index, bins = get(keys.voxel_index, torch.long), get(keys.head_bins, torch.long)
        reward = c.reward_scale * get(TASK_REWARD.name) + get(keys.aux_reward)
        terminal = get("terminal")
        steps = get(RETURN_STEPS.name) if RETURN_STEPS.name in batch else torch.ones_like(reward)
        weights = get("weights") if "weights" in batch else torch.ones_like(reward)

        q_map, head_q = self.online(voxels, proprio, index)
        with torch.no_grad():
            # Terminal rows do not bootstrap: their next states are not evaluated.
            boot = terminal < 0.5
            next_value = torch.zeros_like(reward)
            if boot.any():
                rows = boot.to(batch[keys.next_voxels].device)
                next_voxels = batch[keys.next_voxels][rows].to(self.device, torch.float32)
                next_proprio = batch[keys.next_proprio][rows].to(self.device, torch.float32)
                q_next_online, head_next_online = self.online(next_voxels, next_proprio)
                q_next_target, head_next_target = self.target(next_voxels, next_proprio,
                                                              losses.argmax_voxel(q_next_online))
                next_value[boot] = losses.double_q_next_value(q_next_online, head_next_online, q_next_target,
                                                              head_next_target, c.head_bins)
            target = losses.bellman_target(reward, terminal, next_value, c.gamma, steps)
        errors = losses.td_errors(losses.chosen_q(q_map, head_q, index, bins, c.head_bins), target)
        delta = errors.mean(-1)
        qreg = losses.l1_q_regulariser(q_map, head_q, c.l1_lambda)
        loss = losses.qattention_loss(delta, qreg, weights)
        if c.margin_lambda > 0 or c.ce_lambda > 0:
            demo = get(keys.demo_weight) * weights
        if c.margin_lambda > 0:
            margin = losses.large_margin(q_map, head_q, index, bins, c.head_bins, c.margin)
            loss = loss + c.margin_lambda * (margin * demo).mean()
        if c.ce_lambda > 0:
            ce = losses.cross_entropy(q_map, head_q, index, bins, c.head_bins)
            loss = loss + c.ce_lambda * (ce * demo).mean()

        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_value_(self.online.parameters(), c.grad_clip)
        self.optimizer.step()
        self.soft_update()
        self.last_priorities = losses.td_priorities(delta)

        names = ["total", "qreg", "bellman_translation", *(f"bellman_{h}" for h in c.head_names)]
        values = [loss.detach(), qreg.detach().mean(), *errors.detach().mean(0)]
        logs = {f"losses/{n}/{k}": v for k, v in zip(names, torch.stack(values).tolist())}
        stats = torch.stack([q_map.detach().mean(), target.mean(), reward.mean()]).tolist()
        logs.update({f"train/{n}/{k}": v for k, v in zip(("q_mean", "target_mean", "reward_mean"), stats)})
        return logs

    @torch.no_grad()
    def soft_update(self) -> None:
        """target <- target + tau * (online - target), parameter by parameter."""
        for t, o in zip(self.target.parameters(), self.online.parameters()):
            t.lerp_(o, self.config.tau)

    def state_dict(self) -> dict[str, torch.Tensor]:
        """Flat tensor dict: `online.*`, and when training `target.*` and Adam's `adam.<param>.<slot>`."""
        state = {f"online.{k}": v for k, v in self.online.state_dict().items()}
        if self.training:
            state.update({f"target.{k}": v for k, v in self.target.state_dict().items()})
            for i, slots in self.optimizer.state_dict()["state"].items():
                state.update({f"adam.{i}.{k}": torch.as_tensor(v) for k, v in slots.items()})
        return state

    def load_state_dict(self, state: Mapping[str, torch.Tensor]) -> None:
        """Restore a `state_dict`; a file without target or Adam entries resets them from the online net."""
        part = {p: {k[len(p) + 1:]: v for k, v in state.items() if k.startswith(p + ".")} for p in ("online", "target")}
        self.online.load_state_dict(part["online"])
        if not self.training:
            return
        self.target.load_state_dict(part["target"] or self.online.state_dict())
        adam: dict[int, dict[str, torch.Tensor]] = {}
        for k, v in state.items():
            if k.startswith("adam."):
                _, i, slot = k.split(".", 2)
                adam.setdefault(int(i), {})[slot] = v
        if adam:
            opt = self.optimizer.state_dict()
            self.optimizer.load_state_dict({"state": adam, "param_groups": opt["param_groups"]})

    def save(self, path: str | Path) -> None:
        """Write `state_dict` as safetensors (config in the metadata), atomically."""
        tensors = {k: v.detach().contiguous().cpu() for k, v in self.state_dict().items()}
        with atomic_path(path) as tmp:
            save_file(tensors, str(tmp), metadata={"config": json.dumps(asdict(self.config))})

    def load(self, path: str | Path) -> None:
        """Read a file written by `save` for the same network shape onto this layer's device."""
        with safe_open(str(path), framework="pt") as f:
            saved = json.loads(f.metadata()["config"])
        mine, added = json.loads(json.dumps(asdict(self.config))), asdict(QAttentionConfig())  # added: older files
        differ = {k: (saved.get(k, added[k]), mine[k]) for k in SHAPE_FIELDS if saved.get(k, added[k]) != mine[k]}
        if differ:
            raise ValueError(f"{path}: saved layer differs in network shape (saved, this): {differ}")
        self.load_state_dict(load_file(str(path)))


class LayerAgent(Agent):
    """An `Agent` around one `QAttentionLayer`; NBV and NBP add `act` and their discrete <-> world mapping."""

    layer_config: QAttentionConfig
    layer: QAttentionLayer
    centre: tuple[float, float, float]
    """The point the alignment rotates about (m, world): the viewpoint grid's centre."""
    align: bool
    """Viewpoint-centric alignment on; off, the frame is the world's (phi = 0)."""

    def build(self, training: bool, device: torch.device | str = "cpu") -> None:
        """Create the layer (online, and when training target net and optimiser) on `device`."""
        self.layer = QAttentionLayer(self.layer_config, device, training)

    def update(self, step: int, batch: Mapping[str, torch.Tensor]) -> dict[str, float]:
        """One update of the layer; its priorities are then in `priorities`."""
        return self.layer.update(batch)

    @property
    def priorities(self) -> torch.Tensor | None:
        """Per-sample priorities (N,) of the latest update, normalised to max 1 (sum them over layers)."""
        return self.layer.last_priorities

    def reset(self) -> None:
        """Q-attention layers keep no per-episode state."""

    def frame(self, view: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Alignment centre (N, 3) and azimuth (N,) for current camera views (N, 2), on the layer's device."""
        view = view.to(self.layer.device, torch.float32)
        centre = torch.tensor(self.centre, device=view.device).expand(view.shape[0], 3)
        return centre, view[:, 1] if self.align else torch.zeros_like(view[:, 1])

    def replay_row(self, voxels: torch.Tensor, proprio: torch.Tensor, index: torch.Tensor,
                   bins: torch.Tensor) -> dict[str, torch.Tensor]:
        """The act-time replay fields of this layer (the trainer adds rewards and the next observation)."""
        return self.layer_config.keys.row(voxels=voxels.half(), proprio=proprio, voxel_index=index, head_bins=bins)

    def save(self, path: str | Path) -> None:
        """Write the layer's safetensors file."""
        self.layer.save(path)

    def load(self, path: str | Path) -> None:
        """Read the layer's safetensors file."""
        self.layer.load(path)


def aligned_inputs(points: torch.Tensor, rgb: torch.Tensor, valid: torch.Tensor, proprio: torch.Tensor,
                   bounds: torch.Tensor, centre: torch.Tensor, phi: torch.Tensor,
                   size: int = VOXEL_SIZE, quaternion_sign: str = "w") -> tuple[torch.Tensor, torch.Tensor]:
    """World points/proprio at camera azimuth phi (N,) -> aligned voxels (N, 10, S, S, S) and proprio (N, 12), its
    tool quaternion signed by `quaternion_sign` (`discretise.signed_quaternion`)."""
    grid = aligned_voxelize(points, rgb, valid, bounds, centre, phi, size)
    pos, quat = align_pose(proprio[:, PROPRIO_POSITION], proprio[:, PROPRIO_QUAT], centre, phi)
    aligned = proprio.clone()
    aligned[:, PROPRIO_POSITION], aligned[:, PROPRIO_QUAT] = pos, signed_quaternion(quat, quaternion_sign)
    return grid, aligned
