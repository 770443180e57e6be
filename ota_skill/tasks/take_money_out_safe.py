"""OTA-TakeMoneyOutSafe-v1: RLBench ``take_money_out_safe``, variation 0 (bottom shelf).

**Task Description.** A safe stands on the table at the robot's right, its open front (the
mouth) turned towards the robot: a box with a raised floor, two shelves and a roof, so three
compartments one above the other, each holding a bundle of notes. The robot reaches into the
bottom compartment with a level hand, grasps the bundle by its front end, pulls it out, sets
it down in the placement area on the table in front of the mouth and lets go.

**Occlusion.** The roof, which reaches ``ROOF_OVERHANG`` past the mouth, and the two shelves
hide the bottom compartment and the strip in front of it from the ``overhead`` camera, and
the arm reaching in covers the rest: overhead never sees the bundle. ``front`` looks at the
mouth from the side and sees the pull and the placement area; the ``wrist`` looks straight
into the compartment but, as the hand backs out, not at where it goes.

**Randomizations.** Safe centre uniform in ``SPAWN_XY``; yaw ``MOUTH_YAW`` plus uniform in
``YAW_RANGE``, so the mouth faces from straight left (+y) to 45 deg back towards the robot.
Each bundle is resampled on its shelf in ``MONEY_BOUNDARY`` (safe frame) with yaw in
``MONEY_YAW`` (RLBench: -pi/10..0); the demo's place point in ``PLACE_BOUNDARY`` (safe frame)
with yaw in ``PLACE_YAW`` (RLBench's waypoint ``w3``: +-pi/12).

**Variations.** RLBench has 3 (which shelf); the paper uses variation 0, the bottom shelf,
which is what this task implements (``SHELF = 0``).

**Success Conditions.** The bottom bundle's centre lies inside ``SUCCESS_REGION``, a box on the
table in the safe's frame in front of the mouth (RLBench's ``success_detector`` proximity
sensor over the placement area), and the gripper holds nothing (RLBench's ``NothingGrasped``).

**Robot placement.** The robot base stands ``ROBOT_ADVANCE`` ahead of ManiSkill's table-top
position, towards the table centre, the rest of the scene (objects, fixed cameras, viewpoint sphere,
workspace) where it was, and the rest pose re-solved so that the hand rests where it did (the rule:
``ActiveCameraEnv.ROBOT_ADVANCE``; distances in the card's *Reach* section). The spawn ranges were
sized with the robot at ManiSkill's base: the rest hand they keep the objects clear of has not
moved. The farthest keyframe is the grasp inside the bottom compartment.

**Differences from RLBench.** RLBench's safe lives in a binary scene file; this one is built
from boxes, 22 x 24 x 41 cm, without a door. A bundle is 8 x 4 x 3 cm, narrower than a note,
so that it fits between the Panda's fingers. RLBench samples the yaw over +-pi/2 about a safe
facing the robot; this port narrows it to +-pi/8 about a mouth turned sideways. Turned further
away from the robot, the executor's IK (seeded at the rest pose) finds no level grasp at shelf
height within the Panda's joint limits. Turned further towards the robot, the safe stands
between the front camera and the mouth, and the occlusion pattern (overhead worse than front)
no longer holds. The roof overhangs the mouth so that overhead does not see the pull, and
``SPAWN_XY`` keeps the roof clear of the arm's rest pose at every yaw. The demo drops the
bundle from just above the table: a level hand cannot go lower without touching it.

**Demo keyframes.** pre-grasp level in front of the bundle; grasp (close, fingers across the
bundle, the palm outside the mouth); pull out along the shelf; to the place point, the hand
just clear of the table; release (the bundle drops ~6 cm). Demo viewpoints are computed per
waypoint: the ray from the waypoint along the mouth's normal, turned by ``VIEW_SIDE`` towards
the robot (negative: away from it) and tilted up by ``VIEW_ELEVATION[name]``, meets the
hemisphere. Turn and tilts are the lowest-ROI-entropy choice of a coarse sweep (turn -30..30
deg, tilt 30..60 deg, three seeds) among the rays whose view still sees the bundle under the
roof. The sweep was re-run when the robot stepped up to the table (``ROBOT_ADVANCE``): the
arm reaching in now stands between the mouth and a view from the robot's side, and the old
choice (15 deg towards the robot, tilts 30-60 deg) scored worse than the ``front`` camera.
"""

from __future__ import annotations

import math

import sapien
import torch
from mani_skill.utils.geometry.rotation_conversions import quaternion_multiply
from mani_skill.utils.registration import register_env
from mani_skill.utils.structs.pose import Pose

from ota_skill.sim import ActiveCameraEnv, Keyframe
from ota_skill.sim.build import DARK, METAL, box, build_body
from ota_skill.sim.poses import in_bounds, pose7, rotate, to_local, to_world, tool_quat, yaw_quat

NOTES = (0.35, 0.55, 0.3, 1.0)
"""Colour of the bundles of notes (rgba)."""


@register_env("OTA-TakeMoneyOutSafe-v1", max_episode_steps=ActiveCameraEnv.MAX_STEPS)
class TakeMoneyOutSafeEnv(ActiveCameraEnv):
    """Take the bundle of notes out of the safe's bottom compartment and put it on the table."""

    SAFE_HALF = (0.11, 0.12)
    """Safe outer half sizes (m): depth along its mouth axis (safe x), width (safe y)."""
    WALL = 0.012
    """Thickness of the safe's walls, shelves and roof (m)."""
    ROOF_OVERHANG = 0.16
    """How far the roof reaches past the mouth (m)."""
    FLOOR_TOP = 0.10
    """Height of the bottom compartment's floor (the bottom shelf) above the table (m)."""
    COMPARTMENT_HEIGHTS = (0.10, 0.08, 0.08)
    """Clear height of the bottom, middle and top compartments (m)."""
    NOTES_HALF = (0.04, 0.02, 0.015)
    """Half sizes of a bundle of notes (m): along the shelf depth, across (the grasp axis), height."""
    NOTES_DENSITY = 300.0
    """Density of a bundle (kg/m^3)."""
    ROBOT_ADVANCE = 0.14
    """How far the robot base stands ahead of ManiSkill's (m; the rule: ``ActiveCameraEnv.ROBOT_ADVANCE``)."""
    SPAWN_XY = ((0.03, -0.42), (0.09, -0.38))
    """(low, high) of the safe centre (x, y) (m): the roof stays clear of the arm's rest pose at every yaw."""
    MOUTH_YAW = -3 * math.pi / 8
    """Safe yaw in the middle of the range (rad): the mouth (safe -x) faces left, 22.5 deg back towards the robot."""
    YAW_RANGE = (-math.pi / 8, math.pi / 8)
    """(low, high) of the safe yaw about ``MOUTH_YAW`` (rad)."""
    MONEY_BOUNDARY = ((-0.065, -0.04), (-0.055, 0.04))
    """(low, high) of a bundle centre (x, y) on its shelf, safe frame (m): its front just inside the mouth."""
    MONEY_YAW = (-math.pi / 10, 0.0)
    """(low, high) of a bundle's yaw on its shelf (rad), RLBench's."""
    PLACE_BOUNDARY = ((-0.22, -0.03), (-0.19, 0.03))
    """(low, high) of the demo's place point (x, y), safe frame (m): on the table in front of the mouth."""
    PLACE_YAW = (-math.pi / 12, math.pi / 12)
    """(low, high) of the bundle's yaw at the place point, relative to the safe (rad), RLBench's w3."""
    SUCCESS_REGION = ((-0.34, -0.10, 0.0), (-0.15, 0.10, 0.10))
    """Success box (low, high) for the bundle centre, safe frame (m): over the placement area on the table."""
    SHELF = 0
    """Variation 0: the bottom shelf."""
    PREGRASP_DISTANCE = 0.12
    """Pre-grasp stand-off in front of the bundle, along the mouth axis (m)."""
    GRASP_INSET = 0.025
    """Grasp point depth inside the mouth (m): the palm's lower edge stays outside."""
    GRASP_LIFT = 0.004
    """Grasp point height above the bundle's centre (m): the lower fingertips clear the shelf."""
    PULL = (0.12, 0.01)
    """The pull out of the safe: distance along the mouth axis and lift (m)."""
    PLACE_HEIGHT = 0.08
    """Tool height at the release (m): the hand, 3.2 cm around the tool axis, clears the table; the bundle drops."""
    VIEW_SIDE = math.radians(-30.0)
    """Turn of the demo view rays from the mouth's normal towards the robot (rad; negative: away from it)."""
    VIEW_ELEVATION = dict(pregrasp=math.radians(30.0), grasp=math.radians(30.0), pull=math.radians(40.0),
                          place=math.radians(50.0), release=math.radians(50.0))
    """Upward tilt of each waypoint's demo view ray (rad): steeper as the hand goes in and the bundle comes out."""

    # -- scene --------------------------------------------------------------------------------
    def _shelf_tops(self) -> list[float]:
        """Height of each compartment's floor above the table (m), bottom first."""
        tops, z = [], self.FLOOR_TOP
        for h in self.COMPARTMENT_HEIGHTS:
            tops.append(z)
            z += h + self.WALL
        return tops

    def _load_scene(self, options: dict):
        dx, dy = self.SAFE_HALF
        t = self.WALL
        tops = self._shelf_tops()
        roof = tops[-1] + self.COMPARTMENT_HEIGHTS[-1]
        hz = roof / 2
        # safe frame: origin on the table under the safe centre, mouth towards -x
        shapes = [
            box((t / 2, dy, hz), p=(dx - t / 2, 0, hz), color=DARK),                 # back
            box((dx, t / 2, hz), p=(0, dy - t / 2, hz), color=DARK),                 # sides
            box((dx, t / 2, hz), p=(0, -dy + t / 2, hz), color=DARK),
            box((dx + self.ROOF_OVERHANG / 2, dy, t), p=(-self.ROOF_OVERHANG / 2, 0, roof + t), color=DARK),  # roof
            box((dx, dy, self.FLOOR_TOP / 2), p=(0, 0, self.FLOOR_TOP / 2), color=METAL),  # plinth and floor
        ]
        shapes += [box((dx - t / 2, dy - t, t / 2), p=(-t / 2, 0, z - t / 2), color=METAL) for z in tops[1:]]
        self.safe = build_body(self.scene, "safe", shapes, body_type="kinematic",
                               initial_pose=sapien.Pose(p=[0.25, 0, 0]))
        self.notes = [build_body(self.scene, f"dollar_stack{i}", [box(self.NOTES_HALF, color=NOTES)],
                                 initial_pose=sapien.Pose(p=[0.25, 0, z + self.NOTES_HALF[2]]),
                                 density=self.NOTES_DENSITY)
                      for i, z in enumerate(tops)]
        self.target = self.notes[self.SHELF]
        self.observe_state(notes_pose=self.target, safe_pose=self.safe)

    # -- episode ------------------------------------------------------------------------------
    def _initialize_episode(self, env_idx: torch.Tensor, options: dict):
        super()._initialize_episode(env_idx, options)
        with torch.device(self.device):
            b = len(env_idx)
            safe, yaw = self._sample_table_pose(env_idx, self.SPAWN_XY, self.YAW_RANGE, yaw_offset=self.MOUTH_YAW)
            self._place(self.safe, safe)
            for notes, top in zip(self.notes, self._shelf_tops()):
                local = torch.cat([self._sample(env_idx, *self.MONEY_BOUNDARY),
                                   torch.full((b, 1), top + self.NOTES_HALF[2])], -1)
                turn = self._sample(env_idx, *self.MONEY_YAW)
                self._place(notes, Pose.create_from_pq(to_world(safe, local), yaw_quat(yaw + turn)))
            if not hasattr(self, "place_local"):
                self.place_local = torch.zeros(self.num_envs, 3)
            self.place_local[env_idx] = torch.cat([self._sample(env_idx, *self.PLACE_BOUNDARY),
                                                   self._sample(env_idx, *self.PLACE_YAW)[:, None]], -1)

    def evaluate(self) -> dict:
        in_region = in_bounds(to_local(self.safe.pose, self.target.pose.p), self.SUCCESS_REGION)
        grasped = self.agent.is_grasping(self.target)
        return dict(success=in_region & ~grasped, notes_in_placement=in_region, is_grasped=grasped)

    # -- demo ---------------------------------------------------------------------------------
    def demo_keyframes(self) -> list[Keyframe]:
        safe, notes = self.safe.pose, self.target.pose
        dev = self.device
        x_axis, y_axis = torch.tensor([1.0, 0.0, 0.0], device=dev), torch.tensor([0.0, 1.0, 0.0], device=dev)
        mouth_in, across = rotate(safe.q, x_axis), rotate(safe.q, y_axis)
        up = torch.tensor([0.0, 0.0, 1.0], device=dev).expand_as(mouth_in)
        grasp_q = tool_quat(mouth_in, across)  # level, into the compartment, fingers close across the bundle
        local = to_local(safe, notes.p)
        local[:, 0] = -self.SAFE_HALF[0] + self.GRASP_INSET
        local[:, 2] += self.GRASP_LIFT
        grasp = to_world(safe, local)
        pulled = grasp - mouth_in * self.PULL[0] + up * self.PULL[1]
        place_q = quaternion_multiply(safe.q, yaw_quat(self.place_local[:, 2]))
        place = to_world(safe, torch.cat([self.place_local[:, :2],
                                          torch.full_like(self.place_local[:, :1], self.PLACE_HEIGHT)], -1))
        place_tool_q = tool_quat(rotate(place_q, x_axis), rotate(place_q, y_axis))
        n = self.num_envs
        opened, closed = torch.ones(n, device=dev), torch.zeros(n, device=dev)
        near = across * torch.sign(-across[:, :1])  # the safe's side axis that points towards the robot
        out = -mouth_in * math.cos(self.VIEW_SIDE) + near * math.sin(self.VIEW_SIDE)
        waypoints = [
            ("pregrasp", grasp - mouth_in * self.PREGRASP_DISTANCE, grasp_q, opened),
            ("grasp", grasp, grasp_q, closed),
            ("pull", pulled, grasp_q, closed),
            ("place", place, place_tool_q, closed),
            ("release", place, place_tool_q, opened),
        ]
        tilt = self.VIEW_ELEVATION
        return [Keyframe(name, pose7(p, q), grip,
                         self.view_towards(p, out * math.cos(tilt[name]) + up * math.sin(tilt[name])))
                for name, p, q, grip in waypoints]
