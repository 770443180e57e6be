"""How often a trained policy's greedy layers reproduce the keyframe actions of demos (`keyframe_accuracy`): the
learning curves' measure (``benchmarks/learning_curve.py``, ``python -m ota_skill.train --accuracy``)."""

from __future__ import annotations

import copy
import math
from dataclasses import replace

import numpy as np
import torch

from ota_skill.agents import augment, losses
from ota_skill.agents.discretise import discrete_euler_to_quaternion
from ota_skill.agents.stack import TrainedPolicy
from ota_skill.demos.storage import DEFAULT_ROOT
from ota_skill.sim.executor import rotation_error
from ota_skill.training.demo_replay import augment_config, demo_episodes, demo_views
from ota_skill.training.envs import make_env


def rotation_error_deg(bins: torch.Tensor, label_bins: torch.Tensor, resolution_deg: float) -> torch.Tensor:
    """Angle (deg) between the rotations of two sets of Euler bins (N, 3): 0 when equal (to ~0.005 deg: the bins'
    quaternions are float32), 180 at most."""
    q, r = (discrete_euler_to_quaternion(b, resolution_deg).double() for b in (bins, label_bins))
    return torch.rad2deg(rotation_error(q, r))


@torch.no_grad()
def keyframe_accuracy(policy: TrainedPolicy, task: str, seeds: list[int], root=DEFAULT_ROOT) -> dict[str, float]:
    """How often the greedy layers reproduce the keyframe actions of demos `seeds` (raw transitions, no jitter).

    NBP: its input is the post-NBV keyframe view cropped around the true target's depth-0 voxel; scored are
    the position voxel (exact and within one voxel per axis), each rotation bin, all three, the mean angle
    between the chosen and the keyframe rotation (`nbp/rotation_error_deg`), and the gripper.
    Depth 0: the ROI voxel (exact / within one) and, with viewpoint heads, the viewpoint bins. Each score is
    also given apart for the final waypoint (`<layer>/final/<score>`, the rewarded transition) and the
    others (`<layer>/other/<score>`, reached by value only through bootstrapping), with their counts
    (`transitions/final`, `transitions/other`). Chance = one uniform guess.
    """
    stack = policy.stack
    cfg = replace(stack.config, augmentation=False, roi_jitter=0.0, aux_rewards=False)
    env = None if stack.active else make_env(task, cfg.camera_set)
    views = None if env is None else demo_views(env, task, root)
    hits: dict[str, list[torch.Tensor]] = {}
    finals: list[torch.Tensor] = []
    probe = copy.copy(stack)
    probe.config = cfg
    for ep in demo_episodes(task, len(seeds), root, first_seed=min(seeds)):
        if ep.seed not in seeds:
            continue
        plan = augment.plan_episode(ep, augment_config(cfg), np.random.default_rng(0))
        rows, terminal, _ = augment.demo_rows(probe, ep, plan, views)
        finals.append(terminal)
        for layer in (stack.nbv, stack.nbp):
            n, k = layer.layer_config.name, layer.layer_config.keys
            q_map, head_q = layer.layer.online(rows[k.voxels].to(layer.layer.device, torch.float32),
                                               rows[k.proprio].to(layer.layer.device))
            index = losses.argmax_voxel(q_map).cpu()
            bins = losses.argmax_heads(head_q, layer.layer_config.head_bins).cpu()
            label_index, label_bins = rows[k.voxel_index], rows[k.head_bins]
            hits.setdefault(f"{n}/voxel", []).append((index == label_index).all(-1))
            hits.setdefault(f"{n}/voxel_within_1", []).append(((index - label_index).abs() <= 1).all(-1))
            for k, head in enumerate(layer.layer_config.head_names):
                hits.setdefault(f"{n}/{head}", []).append(bins[:, k] == label_bins[:, k])
            if n == stack.nbp.layer_config.name:
                hits.setdefault(f"{n}/rotation", []).append((bins[:, :3] == label_bins[:, :3]).all(-1))
                hits.setdefault(f"{n}/rotation_error_deg", []).append(
                    rotation_error_deg(bins[:, :3], label_bins[:, :3], stack.nbp.config.rotation_resolution_deg))
    if env is not None:
        env.close()
    final = torch.cat(finals)
    out = {}
    for key, parts in hits.items():
        h = torch.cat(parts).float()
        layer, score = key.split("/", 1)
        out[key] = float(h.mean())
        for part, mask in (("final", final), ("other", ~final)):
            out[f"{layer}/{part}/{score}"] = float(h[mask].mean()) if mask.any() else math.nan
    s = stack.nbp.layer_config.voxel_size
    out["chance/voxel"], out["chance/voxel_within_1"] = 1 / s**3, (3 / s) ** 3
    r = stack.nbp.layer_config.head_bins[0]
    out["chance/rot_axis"], out["chance/rotation"], out["chance/gripper"] = 1 / r, 1 / r**3, 0.5
    out["transitions"] = float(len(final))
    out["transitions/final"], out["transitions/other"] = float(final.sum()), float((~final).sum())
    return out
