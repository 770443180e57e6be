"""Record one scripted demonstration as the authors' fork does (docs/method.md §6).

For each waypoint of the task (``demo_keyframes``): a **viewpoint stage** sweeps the
active camera from where it is to the waypoint's demo viewpoint in steps of at most
``sweep_step`` on each angle, recording a frame at each step (the last is a real observe
step: a keyframe); then a **waypoint stage** executes the waypoint (a real act step),
recording a ``motion`` frame every ``motion_every`` control steps while the arm (and then the
gripper) moves, and the frame after it (a keyframe). Frame 0 is the initial observation.
Motion frames are the start states of C2F-ARM's and the released ``fill_replay``'s demo
augmentation (every 10th frame of an RLBench demo, which records one per 50 ms step).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import torch

from ota_skill.sim import ActiveCameraEnv

STAGES = ("initial", "viewpoint", "waypoint", "motion")
"""Stage label of a frame, stored as its index."""
SWEEP_STEP = math.radians(10.0)
"""Largest camera move between recorded sweep frames (rad); the authors sweep 1 deg and use every 10th frame."""
MOTION_EVERY = 10
"""Control steps between motion frames: at ManiSkill's 20 Hz control, every 0.5 s, as the released every 10th
frame of an RLBench demo (one frame per 50 ms simulation step)."""


@dataclass
class Frame:
    """What training needs of one recorded instant (arrays without the batch axis)."""

    state: np.ndarray
    rgb: np.ndarray
    depth: np.ndarray
    intrinsic: np.ndarray
    extrinsic: np.ndarray
    tcp_pose: np.ndarray
    gripper_open: float
    finger_qpos: np.ndarray
    camera: np.ndarray
    stage: int
    keyframe: bool
    waypoint: int


@dataclass
class DemoEpisode:
    """One demonstration: its frames, the actions of its keyframes, and whether it succeeded."""

    task: str
    seed: int
    success: bool
    failure: str = ""
    frames: list[Frame] = field(default_factory=list)
    view_actions: list[np.ndarray] = field(default_factory=list)
    pose_actions: list[np.ndarray] = field(default_factory=list)
    waypoint_names: list[str] = field(default_factory=list)


def _frame(env: ActiveCameraEnv, obs: dict, stage: str, keyframe: bool, waypoint: int) -> Frame:
    """Frame of env 0 from an observation of the active camera."""
    cam = obs["sensor_data"]["active"]
    par = obs["sensor_param"]["active"]
    extra = obs["extra"]
    return Frame(
        state=env.get_state()[0].cpu().numpy().astype(np.float32),
        rgb=cam["rgb"][0].cpu().numpy(), depth=cam["depth"][0].cpu().numpy(),
        intrinsic=par["intrinsic_cv"][0].cpu().numpy(), extrinsic=par["extrinsic_cv"][0].cpu().numpy(),
        tcp_pose=extra["tcp_pose"][0].cpu().numpy(), gripper_open=float(extra["gripper_open"][0]),
        finger_qpos=extra["finger_qpos"][0].cpu().numpy(), camera=extra["camera"][0].cpu().numpy(),
        stage=STAGES.index(stage), keyframe=keyframe, waypoint=waypoint)


def sweep(start: torch.Tensor, goal: torch.Tensor, step: float = SWEEP_STEP) -> list[torch.Tensor]:
    """Intermediate viewpoints (1, 2) from start to goal, goal excluded, no angle moving more than step."""
    n = max(1, math.ceil((goal - start).abs().max().item() / step))
    return [start + (goal - start) * (k / n) for k in range(1, n)]


def record_demo(env, task: str, seed: int, sweep_step: float = SWEEP_STEP,
                   motion_every: int = MOTION_EVERY) -> DemoEpisode:
    """Run the task's scripted demo on a fresh seeded episode (num_envs = 1) and record it."""
    base: ActiveCameraEnv = env.unwrapped
    if base.num_envs != 1 or not base.observe_enabled:
        raise ValueError("demos are recorded with num_envs=1 and the active camera (camera_set='active')")
    obs, _ = env.reset(seed=seed)
    episode = DemoEpisode(task=task, seed=seed, success=False)
    episode.frames.append(_frame(base, obs, "initial", False, -1))
    keyframes = base.demo_keyframes()
    info = {}
    for i, kf in enumerate(keyframes):
        episode.waypoint_names.append(kf.name)
        for view in sweep(base.viewpoint, kf.view, sweep_step):
            base.set_viewpoint(view)
            episode.frames.append(_frame(base, base.get_obs(), "viewpoint", False, i))
        obs, *_ = env.step({"view": kf.view})
        episode.frames.append(_frame(base, obs, "viewpoint", True, i))
        action = torch.cat([kf.pose, kf.gripper_open[:, None]], dim=-1)
        obs, _, terminated, truncated, info = _act_recording_motion(env, action, episode.frames, i, motion_every)
        episode.frames.append(_frame(base, obs, "waypoint", True, i))
        episode.view_actions.append(kf.view[0].cpu().numpy())
        episode.pose_actions.append(action[0].cpu().numpy())
        if bool(info["fail"][0]):
            status = int(info["execution_status"][0])
            episode.failure = f"waypoint {i} ({kf.name}): execution status {status}"
            break
        if (bool(terminated[0]) or bool(truncated[0])) and i < len(keyframes) - 1 and not bool(info["success"][0]):
            episode.failure = f"episode ended at waypoint {i} ({kf.name})"
            break
    episode.success = bool(info.get("success", torch.zeros(1, dtype=torch.bool))[0])
    if not episode.success and not episode.failure:
        episode.failure = "success condition not met after the last waypoint"
    return episode


def _act_recording_motion(env, action: torch.Tensor, frames: list[Frame], waypoint: int, every: int):
    """One act step that appends a `motion` frame to `frames` every `every` control steps of the motion."""
    base: ActiveCameraEnv = env.unwrapped
    steps = 0

    def keep() -> None:
        nonlocal steps
        steps += 1
        if steps % every == 0:
            frames.append(_frame(base, base.get_obs(), "motion", False, waypoint))

    base.on_control_step = keep
    try:
        return env.step({"pose": action})
    finally:
        base.on_control_step = None
