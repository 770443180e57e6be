"""OTA-MeatOnGrill-v1: RLBench ``meat_on_grill``, variation 0 (put the chicken on the grill).

**Task Description.** The grill of :mod:`ota_skill.tasks._grill` stands on the table right of
the robot, its grate under a raised hood. A chicken drumstick lies on the table area beside
the hood's open side, a steak further along the table. The robot grasps the chicken, lifts it,
slides it in under the roof, puts it down on the grate and lets go.

**Occlusion.** The wrist camera sees little of where it acts: at reset it looks down at the
table in front of the robot, with the chicken at the edge of its view or outside it; over the
chicken it sees the meat and the fingers; lifting the chicken it looks down at the table, and
under the roof it sees the meat in its fingers, never the grate ahead of it. ``overhead`` sees
the table area but not the grate under the roof; ``front`` (at the far end) sees the table area
and, through the hood's far opening, the grate.

**Randomizations.** Grill centre uniform in ``SPAWN_XY`` (m, world), yaw uniform in
``YAW_RANGE``: RLBench samples +-pi; the port keeps the yaws where the Panda reaches under the
roof (see :data:`~ota_skill.tasks._grill.YAW_RANGE`). The chicken's centre is resampled on the
table in ``CHICKEN_SPAWN`` (grill frame, inside the table area beside the grill, rotation 0:
the fork's ``spawn_boundary``), the bone pointing at the grill. The steak lies at ``STEAK_XY``
(grill frame), beyond the grill's far end, clear of the hand.

**Variations.** RLBench has 2 (chicken / steak); the paper uses variation 0, the chicken, which
is what this task implements.

**Success Conditions.** The chicken's centre lies inside ``SUCCESS_REGION`` (grill frame: just
above the grate; RLBench's ``success`` proximity sensor on the grill) and the gripper grasps
nothing (``NothingGrasped``).

**Robot placement.** The robot base stands ``ROBOT_ADVANCE`` ahead of ManiSkill's table-top
position, towards the table centre, the rest of the scene (objects, fixed cameras, viewpoint sphere,
workspace) where it was, and the rest pose re-solved so that the hand rests where it did (the rule:
``ActiveCameraEnv.ROBOT_ADVANCE``; distances in the card's *Reach* section). The spawn ranges were
sized with the robot at ManiSkill's base: the rest hand they keep the objects clear of has not
moved. The farthest keyframe is the place on the grate. The rest pose turns the elbow to the robot's
left (``REST_TURN``), away from the grill, as in ``meat_off_grill``: with the elbow left in the
arm's plane 2 of 30 demos failed (the fingers in the grill, or an approach without an IK solution);
turned, all 30 succeed.

**Differences from RLBench.** As in ``meat_off_grill``: primitives in place of RLBench's binary
scene (:mod:`ota_skill.tasks._grill`: a hooded grill the hand enters sideways, pitched down, as
the Panda's wrist cannot hold a low grasp pointing away from it), a yaw range narrowed from
+-pi, and ``SUCCESS_REGION``, a box just above the grate in the grill frame, for RLBench's
proximity sensor on the grill (its real extents are unknown), checked after each act step rather
than every simulation step. The demo grasps the chicken on the table more steeply
(``TABLE_PITCH``) than under the roof, so it puts the chicken down 25 deg nose-up; the steak is
a distractor only (variation 1 is not implemented).

**Demo keyframes.** approach (hand pointing down, ``PREGRASP_HEIGHT`` above the grasp, open);
grasp (pitched ``TABLE_PITCH``, close); lift to ``CARRY_Z``, hand pointing down; place (slid in
under the roof at the hood's pitch of :func:`~ota_skill.tasks._grill.grasp_quat`, released
``DROP`` above the grate at ``PLACE_Y``). Demo viewpoints are computed: the ray from each
waypoint meets the hemisphere. For the place under the roof it comes in low from the grill's
far end, turned towards its outer side (:data:`~ota_skill.tasks._grill.VIEW_IN`); over the
table it looks steeply down from beyond the grill's outer side
(:data:`~ota_skill.tasks._grill.VIEW_OVER`: from the robot's side the arm stands in the way).
"""

from __future__ import annotations

import math

import torch
from mani_skill.utils.registration import register_env

from ota_skill.sim import ActiveCameraEnv, Keyframe
from ota_skill.tasks import _grill as grill


@register_env("OTA-MeatOnGrill-v1", max_episode_steps=ActiveCameraEnv.MAX_STEPS)
class MeatOnGrillEnv(grill.GrillTask):
    """Put the chicken from the table onto the grate under the grill's hood."""

    ROBOT_ADVANCE = grill.ROBOT_ADVANCE
    """How far the robot base stands ahead of ManiSkill's (m; the rule: ``ActiveCameraEnv.ROBOT_ADVANCE``)."""
    REST_TURN = grill.REST_TURN
    """Joint 1 of the rest pose (rad): the elbow swung to the robot's left, away from the grill."""
    SPAWN_XY = grill.SPAWN_XY
    """(low, high) of the grill centre (x, y) (m, world)."""
    YAW_RANGE = grill.YAW_RANGE
    """(low, high) of the grill yaw (rad)."""
    START_Z = 0.0
    """Height of the surface both meats start on (m, grill frame): the table."""
    CHICKEN_SPAWN = ((-0.02, 0.31), (0.06, 0.37))
    """(low, high) of the chicken centre (x, y) on the table (m, grill frame)."""
    STEAK_XY = (0.23, 0.33)
    """Steak centre on the table beyond the grill's far end (m, grill frame)."""
    SUCCESS_REGION = grill.GRATE_AREA
    """(centre, half sizes) of the success region just above the grate (m, grill frame)."""
    TABLE_PITCH = math.radians(65.0)
    """Downward pitch of the grasp on the table (rad): at the hood's pitch, this low and close, the wrist must roll."""
    PREGRASP_HEIGHT = 0.05
    """Height of the pre-grasp above the grasp, hand pointing down, fingertips just above the chicken (m)."""
    CARRY_Z = 0.15
    """Height the demo lifts the chicken to, hand pointing down, above the grate's edge (m)."""
    PLACE_Y = 0.085
    """Grill-frame y where the demo puts the chicken's centre down on the grate (m)."""
    DROP = 0.015
    """Height above its resting height at which the demo releases the tilted chicken (m)."""

    # -- demo ---------------------------------------------------------------------------------
    def demo_keyframes(self) -> list[Keyframe]:
        g = self.grill.pose
        grasp, place = self._grasp_and_place(self.PLACE_Y, grill.GRATE_Z + grill.CHICKEN_HALF[2] + self.DROP)
        above = grasp + torch.tensor([0.0, 0.0, self.PREGRASP_HEIGHT], device=self.device)
        lifted = grasp.clone()
        lifted[:, 2] = self.CARRY_Z
        tilted, steep, pointing_down = grill.grasp_quat(g), grill.grasp_quat(g, self.TABLE_PITCH), grill.down_quat(g)
        return self._keyframes([
            ("approach", above, pointing_down, True, grill.VIEW_OVER),
            ("grasp", grasp, steep, False, grill.VIEW_OVER),
            ("lift", lifted, pointing_down, False, grill.VIEW_OVER),
            ("place", place, tilted, True, grill.VIEW_IN),
        ])
