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

**Differences from RLBench.** RLBench's grill and meats live in a binary scene file; here they
are primitives (:mod:`ota_skill.tasks._grill`). The hood is a roof on a back and a side wall,
open toward the far end and toward the robot's midline, and the grate stands on legs: the hand
enters sideways, pitched down, because the Panda cannot hold a low grasp pointing away from
itself this close to its base (wrist limit). The yaw range is narrowed from +-pi (reach, and the
roof's corner must stay clear of the hand's rest pose). RLBench's proximity sensor becomes an
explicit box in the grill frame that must hold the chicken's centre (its real extents are
unknown), and success is checked after each act step rather than at every simulation step. The
demo grasps the chicken on the table more steeply (``TABLE_PITCH``) than under the roof, so it
puts the chicken down 25 deg nose-up; the steak is a distractor only (variation 1 is not
implemented).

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
from mani_skill.utils.structs.pose import Pose

from ota_skill.sim import ActiveCameraEnv, Keyframe
from ota_skill.sim.poses import pose7, yaw_quat
from ota_skill.tasks import _grill as grill


@register_env("OTA-MeatOnGrill-v1", max_episode_steps=ActiveCameraEnv.MAX_STEPS)
class MeatOnGrillEnv(ActiveCameraEnv):
    """Put the chicken from the table onto the grate under the grill's hood."""

    SPAWN_XY = grill.SPAWN_XY
    """(low, high) of the grill centre (x, y) (m, world)."""
    YAW_RANGE = grill.YAW_RANGE
    """(low, high) of the grill yaw (rad)."""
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

    # -- scene --------------------------------------------------------------------------------
    def _load_scene(self, options: dict):
        self.grill = grill.build_grill(self.scene)
        self.chicken = grill.build_chicken(self.scene)
        self.steak = grill.build_steak(self.scene)

    # -- episode ------------------------------------------------------------------------------
    def _initialize_episode(self, env_idx: torch.Tensor, options: dict):
        super()._initialize_episode(env_idx, options)
        with torch.device(self.device):
            b = len(env_idx)
            xy = self._sample(env_idx, *self.SPAWN_XY)
            q = yaw_quat(self._sample(env_idx, *self.YAW_RANGE))
            pose = Pose.create_from_pq(torch.cat([xy, torch.zeros(b, 1)], -1), q)
            self.grill.set_pose(pose)
            chicken = torch.cat([self._sample(env_idx, *self.CHICKEN_SPAWN),
                                 torch.full((b, 1), grill.CHICKEN_HALF[2])], -1)
            steak = torch.tensor([*self.STEAK_XY, grill.STEAK_HALF[2]]).expand(b, 3)
            for body, local in ((self.chicken, chicken), (self.steak, steak)):
                body.set_pose(Pose.create_from_pq(grill.to_world(pose, local), q))
                body.set_linear_velocity(torch.zeros(b, 3))
                body.set_angular_velocity(torch.zeros(b, 3))

    def evaluate(self) -> dict:
        local = grill.to_local(self.grill.pose, self.chicken.pose.p)
        placed = grill.in_box(local, self.SUCCESS_REGION)
        released = ~self.agent.is_grasping(self.chicken)
        return dict(success=placed & released, is_placed=placed, is_released=released)

    def _get_obs_extra(self, info: dict) -> dict:
        obs = super()._get_obs_extra(info)
        if "state" in self.obs_mode:
            obs.update(grill_pose=self.grill.pose.raw_pose, chicken_pose=self.chicken.pose.raw_pose,
                       steak_pose=self.steak.pose.raw_pose)
        return obs

    # -- demo ---------------------------------------------------------------------------------
    def demo_keyframes(self) -> list[Keyframe]:
        g = self.grill.pose
        n = self.num_envs
        chicken = grill.to_local(g, self.chicken.pose.p)
        down = chicken.clone()
        down[:, 1], down[:, 2] = self.PLACE_Y, grill.GRATE_Z + grill.CHICKEN_HALF[2] + self.DROP
        grasp, place = grill.grasp_local(chicken), grill.grasp_local(down)
        above = grasp + torch.tensor([0.0, 0.0, self.PREGRASP_HEIGHT], device=self.device)
        lifted = grasp.clone()
        lifted[:, 2] = self.CARRY_Z
        tilted, steep, pointing_down = grill.grasp_quat(g), grill.grasp_quat(g, self.TABLE_PITCH), grill.down_quat(g)
        opened, closed = torch.ones(n, device=self.device), torch.zeros(n, device=self.device)
        view_in, view_over = grill.view_ray(g, grill.VIEW_IN), grill.view_ray(g, grill.VIEW_OVER)
        waypoints = [
            ("approach", above, pointing_down, opened, view_over),
            ("grasp", grasp, steep, closed, view_over),
            ("lift", lifted, pointing_down, closed, view_over),
            ("place", place, tilted, opened, view_in),
        ]
        return [Keyframe(name, pose7(grill.to_world(g, p), q), grip, self.view_towards(grill.to_world(g, p), look))
                for name, p, q, grip, look in waypoints]
