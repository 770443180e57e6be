"""The grill, the meats and the grasp shared by ``meat_off_grill`` and ``meat_on_grill``, and
:class:`GrillTask`, the scene, randomisation and success both tasks have in common.

**Grill frame.** Origin on the table under the grate's centre, z up; at yaw 0 its axes are the
world's. The grill stands right of the robot (world -y): a grate slab at height ``GRATE_Z`` on
two legs and two walls, under a raised hood: a roof ``HOOD_CLEARANCE`` above the grate, carried
by a back wall on the robot's side (-x) and a side wall on the outer side (-y), both down to the
table. The hood is open toward the far end (+x), where the ``front`` camera and the demo
viewpoints look in under the roof (and under the grate), and toward the robot's midline (+y),
where the hand slides in; ``overhead`` sees only the roof.

**Hand clearance.** The hand enters along the grill's -y with its approach pitched
``APPROACH_PITCH`` below the horizontal and its fingers closing along the grill's x: the Panda
holds that pose with a natural arm (a low grasp pointing away from the robot is at its wrist
limit), and the hand and the wrist camera then stand at most ~0.11 m above and ~0.015 m below
the tool point while under the roof, and span +-0.104 m along x. The roof clearance, the
grill's depth and the meat positions leave that room, with the tool point ``GRASP_HEIGHT``
above the chicken's centre.

**Meats.** The chicken is a drumstick: a meat block with its bone and knob along its -y (its
frame is the block's centre, the bone pointing into the hood); the steak is a flat slab. Both
are light (``MEAT_DENSITY``) with friction ``MEAT_FRICTION``, grasped by friction.
"""

from __future__ import annotations

import math

import sapien
import torch
from mani_skill.envs.scene import ManiSkillScene
from mani_skill.utils.structs import Actor
from mani_skill.utils.structs.pose import Pose

from ota_skill.sim import ActiveCameraEnv, Keyframe
from ota_skill.sim.build import DARK, METAL, WHITE, box, build_body, cylinder, sphere
from ota_skill.sim.poses import in_box, pose7, rotate, shifted, to_local, to_world, tool_quat

GRILL_HALF = (0.16, 0.16)
"""Half sizes of the grill's footprint (m), x and y."""
GRATE_Z = 0.10
"""Height of the grate's top above the table (m)."""
GRATE_THICKNESS = 0.012
"""Thickness of the grate slab (m); under it the grill is open towards the far end and the opening."""
LEG_HALF = 0.012
"""Half width of the two square legs under the grate's corners on the opening's side (m)."""
HOOD_CLEARANCE = 0.17
"""Gap between the grate and the underside of the hood's roof (m)."""
HOOD_THICKNESS = 0.01
"""Thickness of the roof and of the walls (m); the roof overhangs the open sides by as much."""
HOOD_RED = (0.62, 0.1, 0.08, 1.0)
"""Colour of the hood (rgba)."""
GRATE_BARS = 13
"""Visual grate bars along y (the slab under them carries the meat)."""

CHICKEN_HALF = (0.02, 0.035, 0.016)
"""Half sizes of the chicken's meat block (m): across (the grasp axis), along the bone, height."""
BONE_RADIUS, BONE_HALF_LENGTH, KNOB_RADIUS = 0.007, 0.02, 0.011
"""The drumstick's bone (a cylinder along -y from the block) and its end knob (m)."""
STEAK_HALF = (0.045, 0.035, 0.008)
"""Half sizes of the steak slab (m)."""
MEAT_DENSITY = 300.0
"""Density of both meats (kg/m^3): the chicken weighs ~30 g."""
MEAT_FRICTION = 1.0
"""Static and dynamic friction of both meats."""
CHICKEN_COLOR, STEAK_COLOR = (0.82, 0.55, 0.3, 1.0), (0.5, 0.12, 0.1, 1.0)
"""Colours of the meats (rgba)."""

SPAWN_XY = ((0.02, -0.41), (0.12, -0.37))
"""(low, high) of the grill centre (x, y) (m, world): right of the robot, the roof clear of the
hand's rest pose (its 0.2 m wide hand reaches y = -0.15 at rest)."""
YAW_RANGE = (math.pi / 16, math.pi / 4)
"""(low, high) of the grill yaw (rad). RLBench samples +-pi; the port narrows it to where the
Panda reaches under the roof: the hood's open side faces the robot's midline, turned a little
away from the robot (turned towards it, the grasp points back at the arm and has no IK
solution; beyond pi/4 the hood's corner meets the hand's rest pose)."""
ROBOT_ADVANCE = 0.15
"""How far the robot base stands ahead of ManiSkill's (m; the rule: ``ActiveCameraEnv.ROBOT_ADVANCE``)."""
REST_TURN = 0.8
"""Joint 1 of the rest pose (rad; ``ActiveCameraEnv.REST_TURN``): the elbow swung to the robot's left, away
from the grill on its right; from a rest pose in the arm's plane the reach in under the hood put the fingers
into the grill on a few seeds (the task docstrings give the counts)."""
TABLE_AREA = ((0.0, 0.33, 0.03), (0.12, 0.12, 0.04))
"""The table area beside the grill, (centre, half sizes) (m, grill frame): where meat_off_grill
succeeds and where meat_on_grill's chicken starts."""
GRATE_AREA = ((0.0, 0.0, GRATE_Z + 0.03), (GRILL_HALF[0], GRILL_HALF[1], 0.03))
"""The region just above the grate, (centre, half sizes) (m, grill frame): meat_on_grill's goal."""

APPROACH_PITCH = math.radians(40.0)
"""Downward pitch of the grasp approach below the grill's -y (rad)."""
GRASP_BACK = 0.015
"""Tool point behind the chicken's centre, away from the bone (m): the fingers hold the block."""
GRASP_HEIGHT = 0.004
"""Tool point above the chicken's centre (m): keeps the fingertips off the surface."""
VIEW_IN = (math.radians(20.0), math.radians(-30.0))
"""(elevation, azimuth from the grill's +x) of the demo view ray under the roof (rad): low, in at
the hood's far opening and turned towards the outer side, it sees deeper under the roof than
one straight along the hood."""
VIEW_OVER = (math.radians(75.0), math.radians(-90.0))
"""(elevation, azimuth) of the demo view ray onto the hood's opening (rad): steeply down from
beyond the grill's outer side, over the roof; from the robot's side its arm stands in the way."""

def build_grill(scene: ManiSkillScene) -> Actor:
    """The grill as one kinematic body in its frame (see the module docstring)."""
    hx, hy = GRILL_HALF
    t, h, g, leg = HOOD_THICKNESS, HOOD_CLEARANCE, GRATE_THICKNESS, LEG_HALF
    top = GRATE_Z + h + t  # roof top
    bar_pitch = 2 * (hx - 0.02) / (GRATE_BARS - 1)
    shapes = [box((hx, hy, g / 2), p=(0, 0, GRATE_Z - g / 2), color=DARK)]                      # grate slab
    shapes += [box((0.003, hy - 0.01, 0.001), p=(-hx + 0.02 + k * bar_pitch, 0, GRATE_Z + 0.001),
                   color=METAL, collision=False) for k in range(GRATE_BARS)]                    # grate bars
    shapes += [box((leg, leg, (GRATE_Z - g) / 2), p=(sx * (hx - leg), hy - leg, (GRATE_Z - g) / 2), color=DARK)
               for sx in (-1, 1)]                                                               # legs at the opening
    shapes += [box((hx + t / 2, hy + t / 2, t / 2), p=(t / 2, t / 2, top - t / 2), color=HOOD_RED),     # roof
               box((t / 2, hy, (top - t) / 2), p=(-hx + t / 2, 0, (top - t) / 2), color=HOOD_RED),     # back wall
               box((hx, t / 2, (top - t) / 2), p=(0, -hy + t / 2, (top - t) / 2), color=HOOD_RED)]     # side wall
    return build_body(scene, "grill", shapes, body_type="kinematic", initial_pose=sapien.Pose(p=[0.08, -0.4, 0]))


def build_chicken(scene: ManiSkillScene) -> Actor:
    """The drumstick: meat block, bone and knob along -y (frame at the block's centre)."""
    by = CHICKEN_HALF[1]
    along_y = (math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4))  # cylinder x axis -> y
    shapes = [box(CHICKEN_HALF, color=CHICKEN_COLOR),
              cylinder(BONE_RADIUS, BONE_HALF_LENGTH, p=(0, -by - BONE_HALF_LENGTH, 0), q=along_y, color=WHITE),
              sphere(KNOB_RADIUS, p=(0, -by - 2 * BONE_HALF_LENGTH, 0), color=WHITE)]
    return build_body(scene, "chicken", shapes, initial_pose=sapien.Pose(p=[0.2, 0.3, CHICKEN_HALF[2]]),
                      friction=MEAT_FRICTION, density=MEAT_DENSITY)


def build_steak(scene: ManiSkillScene) -> Actor:
    """The steak: a flat slab (RLBench's variation 1 target; here a distractor)."""
    return build_body(scene, "steak", [box(STEAK_HALF, color=STEAK_COLOR)],
                      initial_pose=sapien.Pose(p=[0.2, 0.4, STEAK_HALF[2]]),
                      friction=MEAT_FRICTION, density=MEAT_DENSITY)


def approach_local(pitch: float = APPROACH_PITCH) -> torch.Tensor:
    """The grasp approach direction in the grill frame (3,): its -y pitched down by pitch (rad)."""
    return torch.tensor([0.0, -math.cos(pitch), -math.sin(pitch)])


def grasp_quat(grill: Pose, pitch: float = APPROACH_PITCH) -> torch.Tensor:
    """Tool orientation of a meat grasp (N, 4): approach along the grill's -y pitched down by
    pitch (rad), fingers closing along the grill's x."""
    a = approach_local(pitch).to(grill.p.device)
    closing = torch.tensor([1.0, 0.0, 0.0], device=grill.p.device)
    return tool_quat(rotate(grill.q, a), rotate(grill.q, closing))


def grasp_local(chicken_local: torch.Tensor) -> torch.Tensor:
    """Grill-frame tool point (N, 3) that grasps a chicken centred at chicken_local (N, 3)."""
    return chicken_local + torch.tensor([0.0, GRASP_BACK, GRASP_HEIGHT], device=chicken_local.device)


def down_quat(grill: Pose) -> torch.Tensor:
    """Tool orientation pointing straight down, fingers closing along the grill's x (N, 4)."""
    down = torch.tensor([0.0, 0.0, -1.0], device=grill.p.device).expand(len(grill.q), 3)
    return tool_quat(down, rotate(grill.q, torch.tensor([1.0, 0.0, 0.0], device=grill.p.device)))


def view_ray(grill: Pose, ray: tuple[float, float]) -> torch.Tensor:
    """World direction (N, 3) of a demo view ray (elevation, azimuth from the grill's +x) (rad):
    VIEW_IN or VIEW_OVER."""
    elevation, azimuth = ray
    c = math.cos(elevation)
    d = torch.tensor([c * math.cos(azimuth), c * math.sin(azimuth), math.sin(elevation)], device=grill.p.device)
    return rotate(grill.q, d)


class GrillTask(ActiveCameraEnv):
    """The grill tasks' common part: the grill, the chicken and the steak; the grill's pose on the table
    and the meats' in its frame; success when the chicken's centre is in ``SUCCESS_REGION`` and released.

    A task sets ``SPAWN_XY``, ``YAW_RANGE`` (the grill), ``START_Z`` (the surface both meats start on,
    grill frame), ``CHICKEN_SPAWN``, ``STEAK_XY`` and ``SUCCESS_REGION`` (centre, half sizes; grill frame).
    """

    def _load_scene(self, options: dict):
        self.grill = build_grill(self.scene)
        self.chicken = build_chicken(self.scene)
        self.steak = build_steak(self.scene)
        self.observe_state(grill_pose=self.grill, chicken_pose=self.chicken, steak_pose=self.steak)

    def _initialize_episode(self, env_idx: torch.Tensor, options: dict):
        super()._initialize_episode(env_idx, options)
        with torch.device(self.device):
            b = len(env_idx)
            pose, _ = self._sample_table_pose(env_idx, self.SPAWN_XY, self.YAW_RANGE)
            self._place(self.grill, pose)
            chicken = torch.cat([self._sample(env_idx, *self.CHICKEN_SPAWN),
                                 torch.full((b, 1), self.START_Z + CHICKEN_HALF[2])], -1)
            steak = torch.tensor([*self.STEAK_XY, self.START_Z + STEAK_HALF[2]]).expand(b, 3)
            self._place(self.chicken, shifted(pose, chicken))
            self._place(self.steak, shifted(pose, steak))

    def evaluate(self) -> dict:
        placed = in_box(to_local(self.grill.pose, self.chicken.pose.p), self.SUCCESS_REGION)
        released = ~self.agent.is_grasping(self.chicken)
        return dict(success=placed & released, is_placed=placed, is_released=released)

    # -- demo helpers -------------------------------------------------------------------------
    def _grasp_and_place(self, place_y: float, place_z: float) -> tuple[torch.Tensor, torch.Tensor]:
        """Grill-frame tool points (N, 3) that grasp the chicken where it lies and that put it down with
        its centre at grill-frame y = place_y and z = place_z (its x kept)."""
        chicken = to_local(self.grill.pose, self.chicken.pose.p)
        down = chicken.clone()
        down[:, 1], down[:, 2] = place_y, place_z
        return grasp_local(chicken), grasp_local(down)

    def _keyframes(self, waypoints: list[tuple]) -> list[Keyframe]:
        """Keyframes of (name, grill-frame tool point (N, 3), tool orientation (N, 4), gripper open, view ray
        ``VIEW_IN`` or ``VIEW_OVER``): the demo viewpoint is where the ray from the tool point meets the sphere."""
        g = self.grill.pose
        n = self.num_envs
        opened, closed = torch.ones(n, device=self.device), torch.zeros(n, device=self.device)
        return [Keyframe(name, pose7(to_world(g, p), q), opened if is_open else closed,
                         self.view_towards(to_world(g, p), view_ray(g, ray)))
                for name, p, q, is_open, ray in waypoints]
