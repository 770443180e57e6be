"""How often a trained policy's greedy layers reproduce the keyframe actions of demos (`keyframe_accuracy`): the
learning curves' measure (``benchmarks/learning_curve.py``, ``python -m ota_skill.train --accuracy``)."""

from __future__ import annotations

import copy
import math
from dataclasses import replace

import numpy as np
import torch
from mani_skill.utils.structs.pose import Pose

from ota_skill.agents import augment, losses
from ota_skill.agents.discretise import discrete_euler_to_quaternion
from ota_skill.agents.stack import TrainedPolicy
from ota_skill.demos.storage import DEFAULT_ROOT
from ota_skill.sim.executor import flip_about_tool_axis, rotation_error
from ota_skill.training.demo_replay import augment_config, demo_episodes, demo_views
from ota_skill.training.envs import make_env
from ota_skill.vision.voxels import NBP_CROP_HALF_EXTENT


def rotation_error_deg(bins: torch.Tensor, label_bins: torch.Tensor, resolution_deg: float) -> torch.Tensor:
    """Angle (deg) between the rotations of two sets of Euler bins (N, 3): 0 when equal (to ~0.005 deg: the bins'
    quaternions are float32), 180 at most."""
    q, r = (discrete_euler_to_quaternion(b, resolution_deg).double() for b in (bins, label_bins))
    return torch.rad2deg(rotation_error(q, r))


def frame_cameras(stack, episode, plan, views, attr: str) -> torch.Tensor:
    """The camera views (T, 2) of the frames `attr` (`start`, `view_frame`, ...) of a demo's planned rows, as the
    stack saw them (a fixed-camera stack: its initial view)."""
    frames, fixed = episode.frames, None if stack.active else views.initial_view
    shown = [frames[augment.scene_frame(frames, getattr(t, attr), stack.active)] for t in plan]
    return augment.frame_extra(shown, fixed)["camera"]


def nbp_targets(stack, episode, plan, views, index: torch.Tensor, bins: torch.Tensor) -> torch.Tensor:
    """World gripper targets (T, 8) of NBP voxels (T, 3) and bins (T, 4) chosen on a demo's planned rows, decoded in
    the crop and frame those rows were built in and clamped into the workspace as `Stack.act` does."""
    def label(attr: str) -> torch.Tensor:
        return torch.from_numpy(np.stack([getattr(t, attr) for t in plan])).float()

    _, _, centre = stack.encode_roi(label("roi_label"), label("view_label"), frame_cameras(stack, episode, plan,
                                                                                              views, "start"))
    return stack.clamp_pose(stack.nbp.decode(index, bins, centre, frame_cameras(stack, episode, plan, views,
                                                                                 "view_frame")).cpu())


def greedy(agent, rows: dict) -> tuple[torch.Tensor, torch.Tensor]:
    """A layer's greedy voxel (T, 3) and head bins (T, K) on replay rows."""
    k, layer = agent.layer_config.keys, agent.layer
    q_map, head_q = layer.online(rows[k.voxels].to(layer.device, torch.float32), rows[k.proprio].to(layer.device))
    return losses.argmax_voxel(q_map).cpu(), losses.argmax_heads(head_q, agent.layer_config.head_bins).cpu()


def would_execute(env, episode, plan, targets: torch.Tensor) -> torch.Tensor:
    """Whether each world target (T, 8) would be a valid action from its row's start state (T,): above the table
    and solved by the executor's IK (the target or its symmetric twin), as `Executor.execute` decides before it
    moves the arm."""
    base = env.unwrapped
    env.reset(seed=episode.seed)
    ok = []
    for t, target in zip(plan, targets):
        base.set_state(torch.as_tensor(episode.frames[t.start].state)[None].to(base.device))
        pose = Pose.create_from_pq(target[None, :3].to(base.device), target[None, 3:7].to(base.device))
        q0 = base.agent.robot.get_qpos()
        solved = [base.executor.solve_ik(p, q0)[1] for p in (pose, flip_about_tool_axis(pose))]
        ok.append(bool((solved[0] | solved[1]).item()) and float(target[2]) >= base.executor.cfg.min_height)
    return torch.tensor(ok)


@torch.no_grad()
def keyframe_accuracy(policy: TrainedPolicy, task: str, seeds: list[int], root=DEFAULT_ROOT,
                      execute: bool = False) -> dict[str, float]:
    """How often the greedy layers reproduce the keyframe actions of demos `seeds` (raw transitions, no jitter).

    NBP: its input is the post-NBV keyframe view cropped around the true target's depth-0 voxel; scored are
    the position voxel (exact and within one voxel per axis), each rotation bin, all three, the mean angle
    between the chosen and the keyframe rotation (`nbp/rotation_error_deg`), the gripper, and the distance of the
    decoded world target from the keyframe's (`nbp/position_error_cm`, beside `nbp/label_position_error_cm`, the
    distance of the keyframe's own voxel centre: the grid's floor). With `execute`, also whether each decoded
    target would be a valid action from the keyframe's start state (`nbp/would_execute`: `would_execute`).
    Chained, as in closed loop: the NBP's crop centred on the ROI the depth-0 layer chose (in the demo's post-NBV
    view), the decoded target's distance (`nbp/chained_position_error_cm`), whether it is within 1.5 NBP voxels
    of the keyframe's on every axis (`nbp/chained_within_1`, what `nbp/voxel_within_1` allows) and the rotation's
    angle (`nbp/chained_rotation_error_deg`).
    Depth 0: the ROI voxel (exact / within one) and, with viewpoint heads, the viewpoint bins (exact, and within
    one: `<head>_within_1`). Each score is also given apart for the final waypoint (`<layer>/final/<score>`, the
    rewarded transition), the others (`<layer>/other/<score>`, reached by value only through bootstrapping) and the
    first (`<layer>/first/<score>`, the one a closed loop must pass before any other), with their counts
    (`transitions/final`, `transitions/other`, `transitions/first`). Chance = one uniform guess.
    """
    stack = policy.stack
    cfg = replace(stack.config, augmentation=False, roi_jitter=0.0, aux_rewards=False)
    env = make_env(task, cfg.camera_set) if execute or not stack.active else None
    views = None if stack.active else demo_views(env, task, root)
    hits: dict[str, list[torch.Tensor]] = {}
    finals: list[torch.Tensor] = []
    firsts: list[torch.Tensor] = []
    probe = copy.copy(stack)
    probe.config = cfg
    nbp_name = stack.nbp.layer_config.name
    nbp_voxel = 2 * NBP_CROP_HALF_EXTENT / stack.nbp.layer_config.voxel_size

    def add(key: str, value: torch.Tensor) -> None:
        hits.setdefault(key, []).append(value)

    for ep in demo_episodes(task, len(seeds), root, first_seed=min(seeds)):
        if ep.seed not in seeds:
            continue
        plan = augment.plan_episode(ep, augment_config(cfg), np.random.default_rng(0))
        rows, terminal, _ = augment.demo_rows(probe, ep, plan, views)
        finals.append(terminal)
        firsts.append(torch.tensor([t.waypoint == 0 for t in plan]))
        chosen = {}
        for layer in (stack.nbv, stack.nbp):
            n, k = layer.layer_config.name, layer.layer_config.keys
            index, bins = chosen[n] = greedy(layer, rows)
            label_index, label_bins = rows[k.voxel_index], rows[k.head_bins]
            add(f"{n}/voxel", (index == label_index).all(-1))
            add(f"{n}/voxel_within_1", ((index - label_index).abs() <= 1).all(-1))
            for h, head in enumerate(layer.layer_config.head_names):
                add(f"{n}/{head}", bins[:, h] == label_bins[:, h])
                if n != nbp_name:  # viewpoint bins within one (5 deg on the paper's grid)
                    add(f"{n}/{head}_within_1", (bins[:, h] - label_bins[:, h]).abs() <= 1)
            if n != nbp_name:
                continue
            add(f"{n}/rotation", (bins[:, :3] == label_bins[:, :3]).all(-1))
            add(f"{n}/rotation_error_deg",
                rotation_error_deg(bins[:, :3], label_bins[:, :3], stack.nbp.config.rotation_resolution_deg))
            truth = torch.from_numpy(np.stack([t.pose_label[:3] for t in plan])).float()
            targets, floor = (nbp_targets(probe, ep, plan, views, i, b)
                              for i, b in ((index, bins), (label_index, label_bins)))
            add(f"{n}/position_error_cm", 100 * (targets[:, :3] - truth).norm(dim=-1))
            add(f"{n}/label_position_error_cm", 100 * (floor[:, :3] - truth).norm(dim=-1))
            if execute:
                add(f"{n}/would_execute", would_execute(env, ep, plan, targets))
        # chained: the NBP's crop centred on the ROI the depth-0 layer chose, as in closed loop
        roi = stack.nbv.decode(*chosen[stack.nbv.layer_config.name], frame_cameras(probe, ep, plan, views, "start"))[0]
        chain = [replace(t, roi_label=r.numpy()) for t, r in zip(plan, roi.cpu())]
        chained_rows, _, _ = augment.demo_rows(probe, ep, chain, views)
        index, bins = greedy(stack.nbp, chained_rows)
        error = nbp_targets(probe, ep, chain, views, index, bins)[:, :3] - truth
        add(f"{nbp_name}/chained_position_error_cm", 100 * error.norm(dim=-1))
        add(f"{nbp_name}/chained_rotation_error_deg", rotation_error_deg(
            bins[:, :3], chained_rows[stack.nbp.layer_config.keys.head_bins][:, :3],
            stack.nbp.config.rotation_resolution_deg))
        add(f"{nbp_name}/chained_within_1", (error.abs() <= 1.5 * nbp_voxel).all(-1))
    if env is not None:
        env.close()
    final, first = torch.cat(finals), torch.cat(firsts)
    out = {}
    for key, parts in hits.items():
        h = torch.cat(parts).float()
        layer, score = key.split("/", 1)
        out[key] = float(h.mean())
        for part, mask in (("final", final), ("other", ~final), ("first", first)):
            out[f"{layer}/{part}/{score}"] = float(h[mask].mean()) if mask.any() else math.nan
    s = stack.nbp.layer_config.voxel_size
    out["chance/voxel"], out["chance/voxel_within_1"] = 1 / s**3, (3 / s) ** 3
    r = stack.nbp.layer_config.head_bins[0]
    out["chance/rot_axis"], out["chance/rotation"], out["chance/gripper"] = 1 / r, 1 / r**3, 0.5
    out["transitions"] = float(len(final))
    out["transitions/final"], out["transitions/other"] = float(final.sum()), float((~final).sum())
    out["transitions/first"] = float(first.sum())
    return out
