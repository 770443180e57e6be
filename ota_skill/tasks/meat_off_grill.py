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

**Differences from RLBench.** RLBench's grill and meats live in a binary scene file; here they
are primitives (:mod:`ota_skill.tasks._grill`). The hood is a roof on a back and a side wall,
open toward the far end and toward the robot's midline, and the grate stands on legs: the hand
enters sideways, pitched down, because the Panda cannot hold a low grasp pointing away from
itself this close to its base (wrist limit). The yaw range is narrowed from +-pi (reach, and the
roof's corner must stay clear of the hand's rest pose). RLBench's proximity sensor becomes an
explicit box in the grill frame that must hold the chicken's centre (its real extents are
unknown), and success is checked after each act step rather than at every simulation step. The
steak is a distractor only (variation 1 is not implemented).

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
from mani_skill.utils.structs.pose import Pose

from ota_skill.sim import ActiveCameraEnv, Keyframe
from ota_skill.sim.poses import pose7, yaw_quat
from ota_skill.tasks import _grill as grill


@register_env("OTA-MeatOffGrill-v1", max_episode_steps=ActiveCameraEnv.MAX_STEPS)
class MeatOffGrillEnv(ActiveCameraEnv):
    """Take the chicken from under the grill's hood onto the table beside it."""

    SPAWN_XY = grill.SPAWN_XY
    """(low, high) of the grill centre (x, y) (m, world)."""
    YAW_RANGE = grill.YAW_RANGE
    """(low, high) of the grill yaw (rad)."""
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
                                 torch.full((b, 1), grill.GRATE_Z + grill.CHICKEN_HALF[2])], -1)
            steak = torch.tensor([*self.STEAK_XY, grill.GRATE_Z + grill.STEAK_HALF[2]]).expand(b, 3)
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
        down[:, 1], down[:, 2] = self.PLACE_Y, grill.CHICKEN_HALF[2] + self.DROP
        grasp, place = grill.grasp_local(chicken), grill.grasp_local(down)
        lifted = grasp + torch.tensor([0.0, 0.0, self.LIFT], device=self.device)
        clear = lifted.clone()
        clear[:, 1] = self.CLEAR_Y
        above = clear.clone()
        above[:, 2] = self.APPROACH_Z
        tilted, pointing_down = grill.grasp_quat(g), grill.down_quat(g)
        opened, closed = torch.ones(n, device=self.device), torch.zeros(n, device=self.device)
        view_in, view_over = grill.view_ray(g, grill.VIEW_IN), grill.view_ray(g, grill.VIEW_OVER)
        waypoints = [
            ("approach", above, pointing_down, opened, view_over),
            ("grasp", grasp, tilted, closed, view_in),
            ("lift", lifted, tilted, closed, view_in),
            ("withdraw", clear, tilted, closed, view_in),
            ("place", place, tilted, opened, view_in),
        ]
        return [Keyframe(name, pose7(grill.to_world(g, p), q), grip, self.view_towards(grill.to_world(g, p), look))
                for name, p, q, grip, look in waypoints]
