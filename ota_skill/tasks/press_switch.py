"""OTA-PressSwitch-v1: RLBench ``press_switch`` (flip a lever switch).

**Task Description.** A switch box stands on the table with a lever on a revolute joint at
its top. The lever starts tilted towards the robot; the robot pushes its tip with closed
fingers until the lever has turned past the threshold.

**Occlusion.** Low by design: the control task of the set. The lever sits in the open on a
short box, seen from the front, from above and from the wrist alike.

**Randomizations.** Box centre uniform in ``SPAWN_XY``; yaw uniform in ``YAW_RANGE``. RLBench
samples the default +-pi; this port narrows it to +-pi/4 so the push direction stays within
the Panda's reach from the robot side (documented in the task card).

**Variations.** One (RLBench has one).

**Success Conditions.** The lever joint has turned more than ``FLIP_THRESHOLD`` = 1.0 rad from
its initial angle (RLBench's ``JointCondition(joint, 1.0)``; the joint is revolute here).

**Robot placement.** The robot base stands ``ROBOT_ADVANCE`` ahead of ManiSkill's table-top
position, towards the table centre, the rest of the scene (objects, fixed cameras, viewpoint sphere,
workspace) where it was, and the rest pose re-solved so that the hand rests where it did (the rule:
``ActiveCameraEnv.ROBOT_ADVANCE``; distances in the card's *Reach* section). The spawn ranges were
sized with the robot at ManiSkill's base: the rest hand they keep the objects clear of has not
moved. The farthest keyframe is the push of a box at the far end of ``SPAWN_XY``.

**Differences from RLBench.** The switch geometry and joint type are not visible in RLBench's
Python code; this port uses a revolute lever on a box, resting on its lower stop, and narrows
the yaw range (above). The lever is pushed with closed fingers, as a person flips a switch.

**Demo keyframes.** above the lever tip (fingers closed); behind the tip; push through.
Demo viewpoints are computed: the ray from the waypoint tilted up from the push direction's
side meets the hemisphere.
"""

from __future__ import annotations

import math

import sapien
import torch
from mani_skill.utils.registration import register_env

from ota_skill.sim import ActiveCameraEnv, Keyframe
from ota_skill.sim.build import DARK, RED, WHITE, Link, box, build_articulated
from ota_skill.sim.poses import pose7, rotate, tool_quat


@register_env("OTA-PressSwitch-v1", max_episode_steps=ActiveCameraEnv.MAX_STEPS)
class PressSwitchEnv(ActiveCameraEnv):
    """Flip a lever switch past 1 rad."""

    BOX_HALF = (0.06, 0.06, 0.03)
    """Switch box half sizes (m)."""
    LEVER_HALF = (0.012, 0.012, 0.05)
    """Lever half sizes (m): it stands along its joint frame's z."""
    LEVER_LIMITS = (-0.6, 1.1)
    """Lever joint range (rad); positive tilts the tip away from the robot."""
    LEVER_START = -0.6
    """Initial lever angle (rad): tilted towards the robot, resting on its lower stop."""
    FLIP_THRESHOLD = 1.0
    """Success: the lever turned by more than this (rad)."""
    ROBOT_ADVANCE = 0.11
    """How far the robot base stands ahead of ManiSkill's (m; the rule: ``ActiveCameraEnv.ROBOT_ADVANCE``)."""
    SPAWN_XY = ((-0.05, -0.15), (0.10, 0.15))
    """(low, high) of the box centre (x, y) (m)."""
    YAW_RANGE = (-math.pi / 4, math.pi / 4)
    """(low, high) of the box yaw (rad)."""
    STANDOFF = 0.05
    """Distance behind the lever tip where the push starts (m)."""
    PUSH_END = (0.03, 0.045)
    """Where the push ends: ahead of and above the hinge (m); the lever then stands past the threshold."""
    VIEW_ELEVATION = math.radians(45.0)
    """Upward tilt of the demo view ray (rad)."""

    # -- scene --------------------------------------------------------------------------------
    def _load_scene(self, options: dict):
        bx, by, bz = self.BOX_HALF
        lx, ly, lz = self.LEVER_HALF
        # joint axis: the box's y axis (rotate the joint frame +90 deg about z), hinge on top of the box
        hinge = sapien.Pose(p=[0, 0, 2 * bz], q=[math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)])
        lever = Link("lever", [box((lx, ly, lz), p=(0, 0, lz), color=RED),
                               box((0.02, 0.02, 0.012), p=(0, 0, 0.012), color=DARK)],
                     "revolute", hinge, self.LEVER_LIMITS, friction=0.02, damping=0.05)
        self.switch = build_articulated(self.scene, "switch", [box((bx, by, bz), p=(0, 0, bz), color=WHITE)],
                                        [lever], initial_pose=sapien.Pose(p=[0.05, 0, 0]))
        self.lever_joint = self.switch.joints_map["lever_joint"]
        self.observe_state(lever_qpos=self.lever_joint, switch_pose=self.switch)

    # -- episode ------------------------------------------------------------------------------
    def _initialize_episode(self, env_idx: torch.Tensor, options: dict):
        super()._initialize_episode(env_idx, options)
        pose, _ = self._sample_table_pose(env_idx, self.SPAWN_XY, self.YAW_RANGE)
        self._place(self.switch, pose, qpos=torch.full((len(env_idx), 1), self.LEVER_START, device=self.device))

    def evaluate(self) -> dict:
        turned = (self.lever_joint.qpos - self.LEVER_START).abs()
        return dict(success=turned > self.FLIP_THRESHOLD, lever_turn=turned)

    # -- demo ---------------------------------------------------------------------------------
    def demo_keyframes(self) -> list[Keyframe]:
        q = self.switch.pose.q
        hinge_h = 2 * self.BOX_HALF[2]
        reach = 2 * self.LEVER_HALF[2] - 0.015
        a = self.LEVER_START
        tip_local = torch.tensor([reach * math.sin(a), 0.0, hinge_h + reach * math.cos(a)], device=self.device)
        tip = self.switch.pose.p + rotate(q, tip_local)
        hinge = self.switch.pose.p + rotate(q, torch.tensor([0.0, 0.0, hinge_h], device=self.device))
        push = rotate(q, torch.tensor([1.0, 0.0, 0.0], device=self.device))
        up = torch.tensor([0.0, 0.0, 1.0], device=self.device).expand_as(push)
        side = torch.cross(up, push, dim=-1)
        down_q = tool_quat(-up, side)  # fingers point down, close across the push direction
        start = tip - push * self.STANDOFF - up * 0.01
        n = self.num_envs
        closed = torch.zeros(n, device=self.device)
        view = self.view_towards(tip, -push * math.cos(self.VIEW_ELEVATION) + side * 0.5 + up * math.sin(self.VIEW_ELEVATION))
        waypoints = [
            ("above", start + up * 0.08, closed),
            ("behind", start, closed),
            ("push", hinge + push * self.PUSH_END[0] + up * self.PUSH_END[1], closed),
        ]
        return [Keyframe(name, pose7(p, down_q), grip, view) for name, p, grip in waypoints]
