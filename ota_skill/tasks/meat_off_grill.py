"""OTA-MeatOffGrill-v1: RLBench ``meat_off_grill``, variation 0 (take the chicken off the grill).

**Task Description.** A grill stands on the table right of the robot, with a raised hood over
its grate (geometry in :mod:`ota_skill.tasks._grill`). A chicken drumstick and a steak lie on
the grate under the hood. The robot reaches in through the hood's side that faces its midline,
grasps the chicken, takes it out, puts it down on the table area beside the grill and lets go.

**Occlusion.** The roof covers the whole grate, so ``overhead`` sees only the roof. The wrist
camera looks down at the table in front of the robot at reset, where the grill is out of view;
from the pre-grasp, pointing down in front of the hood, it sees the table and the grate's edge,
and the chicken only once the hand slides in under the roof. ``front`` (at the far end) looks
in through the hood's far opening onto the grate and the chicken.

**Randomizations.** Grill centre uniform in ``SPAWN_XY`` (m, world), yaw uniform in
``YAW_RANGE``: RLBench samples +-pi; the port keeps the yaws where the Panda reaches under the
roof (see :data:`~ota_skill.tasks._grill.YAW_RANGE`). The chicken's centre is resampled on the
grate in ``CHICKEN_SPAWN`` (grill frame, rotation 0: the fork's ``spawn_boundary``), which is
narrow because the 0.2 m wide hand must stay clear of the hood's back wall and the roof must
stay above the arm. The steak lies at ``STEAK_XY`` (grill frame), deeper under the hood.

**Variations.** RLBench has 2 (chicken / steak); the paper uses variation 0, the chicken, which
is what this task implements.

**Success Conditions.** The chicken's centre lies inside ``SUCCESS_REGION`` (grill frame: the
table area beside the grill's open side; RLBench's ``success`` proximity sensor) and the
gripper grasps nothing (``NothingGrasped``).

**Robot placement.** The robot base stands ``ROBOT_ADVANCE`` ahead of ManiSkill's table-top
position, towards the table centre, the rest of the scene (objects, fixed cameras, viewpoint sphere,
workspace) where it was, and the rest pose re-solved so that the hand rests where it did (the rule:
``ActiveCameraEnv.ROBOT_ADVANCE``; distances in the card's *Reach* section). The spawn ranges were
sized with the robot at ManiSkill's base: the rest hand they keep the objects clear of has not
moved. The farthest keyframe is the grasp under the hood. The rest pose turns the elbow to the
robot's left (``REST_TURN``), away from the grill: with the base this near and the elbow left in the
arm's plane, the path in under the hood swept the fingers into the grill on 3 of 30 demos; turned,
all 30 succeed.

**Differences from RLBench.** The grill and the meats are primitives, not RLBench's binary
scene: the hooded grill of :mod:`ota_skill.tasks._grill`, which the hand enters sideways and
pitched down (the Panda's wrist limit rules out a low grasp pointing away from it), its yaw
narrowed from +-pi. ``SUCCESS_REGION``, a box on the table in the grill frame, stands in for
RLBench's proximity sensor (its real extents are unknown) and is checked after each act step,
not every simulation step. The steak is a distractor only (variation 1 is not implemented).

**Demo keyframes.** approach (hand pointing down above the table in front of the hood's
opening, open); grasp (slid in under the roof, close); lift by ``LIFT``; withdraw out of the
hood to ``CLEAR_Y``; place (release ``DROP`` above the table at ``PLACE_Y``). From grasp on the
tool keeps the pitched grasp orientation of :func:`~ota_skill.tasks._grill.grasp_quat`. Demo
viewpoints are computed: the ray from each waypoint meets the hemisphere. From the grasp on it
comes in low from the grill's far end, turned towards its outer side
(:data:`~ota_skill.tasks._grill.VIEW_IN`: under the roof, and past the open side onto the table);
for the approach in front of the opening it looks steeply down from beyond the grill's outer
side (:data:`~ota_skill.tasks._grill.VIEW_OVER`: from the robot's side the arm stands in the way).
"""

from __future__ import annotations

import torch
from mani_skill.utils.registration import register_env

from ota_skill.sim import ActiveCameraEnv, Keyframe
from ota_skill.tasks import _grill as grill


@register_env("OTA-MeatOffGrill-v1", max_episode_steps=ActiveCameraEnv.MAX_STEPS)
class MeatOffGrillEnv(grill.GrillTask):
    """Take the chicken from under the grill's hood onto the table beside it."""

    ROBOT_ADVANCE = grill.ROBOT_ADVANCE
    """How far the robot base stands ahead of ManiSkill's (m; the rule: ``ActiveCameraEnv.ROBOT_ADVANCE``)."""
    REST_TURN = grill.REST_TURN
    """Joint 1 of the rest pose (rad): the elbow swung to the robot's left, away from the grill."""
    SPAWN_XY = grill.SPAWN_XY
    """(low, high) of the grill centre (x, y) (m, world)."""
    YAW_RANGE = grill.YAW_RANGE
    """(low, high) of the grill yaw (rad)."""
    START_Z = grill.GRATE_Z
    """Height of the surface both meats start on (m, grill frame): the grate's top."""
    CHICKEN_SPAWN = ((-0.02, 0.085), (0.06, 0.11))
    """(low, high) of the chicken centre (x, y) on the grate (m, grill frame)."""
    STEAK_XY = (0.0, -0.095)
    """Steak centre on the grate, deeper under the hood than the chicken's bone (m, grill frame)."""
    SUCCESS_REGION = grill.TABLE_AREA
    """(centre, half sizes) of the success region on the table beside the grill (m, grill frame)."""
    CLEAR_Y = 0.29
    """Grill-frame y of the tool point where the held chicken is out of the hood (m)."""
    PLACE_Y = 0.32
    """Grill-frame y where the demo puts the chicken's centre down (m)."""
    APPROACH_Z = 0.17
    """Height of the pre-grasp in front of the hood's opening, hand pointing down (m)."""
    LIFT = 0.03
    """Height the demo lifts the chicken while withdrawing it (m)."""
    DROP = 0.01
    """Height above its resting height at which the demo releases the chicken (m)."""

    # -- demo ---------------------------------------------------------------------------------
    def demo_keyframes(self) -> list[Keyframe]:
        grasp, place = self._grasp_and_place(self.PLACE_Y, grill.CHICKEN_HALF[2] + self.DROP)
        lifted = grasp + torch.tensor([0.0, 0.0, self.LIFT], device=self.device)
        clear = lifted.clone()
        clear[:, 1] = self.CLEAR_Y
        above = clear.clone()
        above[:, 2] = self.APPROACH_Z
        tilted, pointing_down = grill.grasp_quat(self.grill.pose), grill.down_quat(self.grill.pose)
        return self._keyframes([
            ("approach", above, pointing_down, True, grill.VIEW_OVER),
            ("grasp", grasp, tilted, False, grill.VIEW_IN),
            ("lift", lifted, tilted, False, grill.VIEW_IN),
            ("withdraw", clear, tilted, False, grill.VIEW_IN),
            ("place", place, tilted, True, grill.VIEW_IN),
        ])
