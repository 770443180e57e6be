"""Where a task's scene lies for its robot: the demo keyframes' distances from the shoulder, how near the
resting robot comes to the task's objects, and where the NBV workspace runs relative to the shoulder.

RLBench's Panda reaches these tasks with room to spare (the centre of each task's keyframe extent lies about
0.47-0.61 m ahead of its shoulder); the Panda reaches about 0.855 m. Every layout here keeps each demo
keyframe of the seeds in ``SEEDS`` within ``REACH`` of the shoulder (`tests/test_layout.py`); each task places
its robot for that (``ActiveCameraEnv.ROBOT_ADVANCE``). `survey` measures one task; the task cards print it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

SHOULDER_LINK = "panda_link2"
"""The Panda link whose origin is the shoulder (joint 2's axis, 0.333 m above the base)."""
REACH = (0.25, 0.70)
"""(low, high) of every demo keyframe's distance from the shoulder (m): within the Panda's 0.855 m with room
for a learned target a few centimetres past the demo's, and not so near that the arm folds onto itself."""
SEEDS = range(50)
"""The episode seeds a layout is checked over (the demos use 0-29)."""
CLEARANCE = 0.01
"""Least gap between the resting robot and any task object at reset (m)."""
ROBOT_PREFIXES = ("panda", "camera")
"""Name prefixes of the robot's links (the arm, the hand, the wrist camera's body)."""


@dataclass(frozen=True)
class Survey:
    """What `survey` measured over a task's seeds."""

    distances: torch.Tensor
    """Distance of each demo keyframe from the shoulder, (seeds, keyframes) (m)."""
    names: tuple[str, ...]
    """The keyframes' names, in order."""
    clearance: float
    """Least gap between the resting robot and a task object over the seeds (m); inf where no pair came
    within PhysX's contact distance (a few centimetres)."""
    bounds_ahead: tuple[float, float]
    """Where ``SCENE_BOUNDS`` runs along x, from its near to its far face, ahead of the shoulder (m)."""


def robot_clearance(env) -> float:
    """Least gap between the robot's links and the task's objects in the contacts PhysX holds (m; inf if none).
    Call after one control step, so the contacts are computed."""
    gap = math.inf
    for contact in env.unwrapped.scene.px.get_contacts():
        names = [body.entity.name for body in contact.bodies]
        robot = [n.startswith(ROBOT_PREFIXES) for n in names]
        if any(robot) and not all(robot):
            gap = min(gap, min(point.separation for point in contact.points))
    return gap


def survey(env, seeds=SEEDS) -> Survey:
    """Reset a task's env (num_envs 1; no rendering needed) at each seed: the keyframes' distances from the
    shoulder, and the resting robot's clearance after one control step that holds its joints."""
    base = env.unwrapped
    rows, names, gap = [], (), math.inf
    for seed in seeds:
        env.reset(seed=int(seed))
        shoulder = base.agent.robot.links_map[SHOULDER_LINK].pose.p
        keyframes = base.demo_keyframes()
        names = tuple(kf.name for kf in keyframes)
        rows.append(torch.stack([(kf.pose[0, :3] - shoulder[0]).norm() for kf in keyframes]))
        base.drive(base.agent.robot.get_qpos()[:, :7])
        gap = min(gap, robot_clearance(env))
    x_shoulder = float(base.agent.robot.links_map[SHOULDER_LINK].pose.p[0, 0])
    lo, hi = base.SCENE_BOUNDS[0] + base.grid.centre[0], base.SCENE_BOUNDS[3] + base.grid.centre[0]
    return Survey(torch.stack(rows), names, gap, (lo - x_shoulder, hi - x_shoulder))
