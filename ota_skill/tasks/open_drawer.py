"""OTA-OpenDrawer-v1: RLBench ``open_drawer``, variation 0 (pull the bottom drawer open).

**Task Description.** A chest of three drawers stands on the table with its drawer fronts
facing the robot's right (world -y at zero yaw). The robot grasps the bottom drawer's bar
handle and pulls the drawer out.

**Occlusion.** The chest's top overhangs the drawer fronts by 0.22 m, a worktop over the
space where the hand grasps and pulls, so the ``overhead`` camera sees only the top and none
of the handles (RLBench's overhead camera cannot see the bottom handle). ``front`` sees the fronts edge-on, better or worse with the yaw; the wrist sees the
handle only once the hand is in front of it.

**Randomizations.** Chest centre uniform in ``SPAWN_XY``; yaw about z uniform in
``YAW_RANGE`` (RLBench: +-pi/8).

**Variations.** RLBench has 3 (bottom / middle / top); the paper uses variation 0 only, which
is what this task implements (``DRAWER = "bottom"``).

**Success Conditions.** The bottom drawer's prismatic joint has moved more than
``OPEN_THRESHOLD`` = 0.15 m from its initial position (RLBench's ``JointCondition``).

**Robot placement.** The robot base stands ``ROBOT_ADVANCE`` ahead of ManiSkill's table-top
position, towards the table centre, the rest of the scene (objects, fixed cameras, viewpoint sphere,
workspace) where it was, and the rest pose re-solved so that the hand rests where it did (the rule:
``ActiveCameraEnv.ROBOT_ADVANCE``; distances in the card's *Reach* section). The spawn ranges were
sized with the robot at ManiSkill's base: the rest hand they keep the objects clear of has not
moved. The farthest keyframe is the grasp of a chest at the far end of ``SPAWN_XY``. The rest pose
turns the elbow to the robot's right (``REST_TURN``): with the base this near, an elbow left in the
arm's plane meets the worktop on the way to a handle near the base (2 of 30 demos failed so; turned,
all 30 succeed).

**Differences from RLBench.** RLBench's cabinet geometry lives in a binary scene file; this
chest is built from boxes with a vertical bar handle (the Panda closes across it: a
horizontal bar at this height would put the 0.2 m-wide hand into the table). The drawers face
sideways rather than at the robot so that the front camera sees them edge-on rather than
from behind, and the chest stands far enough in +y that the hand, starting above the
workspace, clears the worktop's edge on its way down to the handle.

**Demo keyframes.** pre-grasp in front of the vertical bar handle; grasp (close); pull out 0.18 m.
Demo viewpoints are computed: the ray from each waypoint along the drawer-front normal,
tilted up by ``VIEW_ELEVATION``, meets the hemisphere.
"""

from __future__ import annotations

import math

import sapien
import torch
from mani_skill.utils.registration import register_env

from ota_skill.sim import ActiveCameraEnv, Keyframe
from ota_skill.sim.build import DARK, METAL, Link, box, build_articulated, cylinder
from ota_skill.sim.poses import pose7, rotate, tool_quat


@register_env("OTA-OpenDrawer-v1", max_episode_steps=ActiveCameraEnv.MAX_STEPS)
class OpenDrawerEnv(ActiveCameraEnv):
    """Open the bottom drawer of a chest whose top hides the handles from above."""

    CHEST_HALF = (0.16, 0.18, 0.23)
    """Chest body half sizes (m): depth along the drawer axis, width, height."""
    TOP_OVERHANG = 0.22
    """How far the top slab reaches past the drawer fronts (m)."""
    DRAWER_HEIGHTS = (0.115, 0.235, 0.355)
    """Centre heights of the bottom, middle and top drawer fronts above the table (m)."""
    DRAWER_HALF = (0.13, 0.15, 0.052)
    """Drawer box half sizes (m): depth, width, height."""
    HANDLE_OFFSET = 0.04
    """Handle bar axis distance in front of the drawer face (m)."""
    HANDLE_RADIUS, HANDLE_HALF_LENGTH = 0.008, 0.035
    """Radius and half length of the vertical bar handle (m)."""
    DRAWER_TRAVEL = 0.25
    """Prismatic joint range of each drawer (m)."""
    ROBOT_ADVANCE = 0.14
    """How far the robot base stands ahead of ManiSkill's (m; the rule: ``ActiveCameraEnv.ROBOT_ADVANCE``)."""
    REST_TURN = -0.6
    """Joint 1 of the rest pose (rad; ``ActiveCameraEnv.REST_TURN``): the elbow swung to the robot's right,
    away from the chest on its left, whose worktop it met reaching for a handle near the base."""
    SPAWN_XY = ((-0.12, 0.55), (-0.02, 0.60))
    """(low, high) of the chest centre (x, y) (m)."""
    YAW_RANGE = (-math.pi / 8, math.pi / 8)
    """(low, high) of the chest yaw about z (rad), RLBench's base_rotation_bounds."""
    OPEN_THRESHOLD = 0.15
    """Success: the bottom drawer opened by more than this (m)."""
    DRAWER = "bottom"
    """Variation 0."""
    PREGRASP_DISTANCE = 0.08
    """Pre-grasp stand-off in front of the handle (m)."""
    PULL_DISTANCE = 0.18
    """How far the demo pulls the handle (m)."""
    VIEW_ELEVATION = math.radians(30.0)
    """Upward tilt of the demo view ray from the drawer-front normal (rad)."""

    # -- scene --------------------------------------------------------------------------------
    def _load_scene(self, options: dict):
        dx, dy, dz = self.CHEST_HALF
        t = 0.01  # wall thickness (m)
        # chest frame: origin on the table under the chest centre; drawers slide along -y
        shell = [
            box((dx, t, dz), p=(0, dy - t, dz)),                      # back
            box((t, dy, dz), p=(-dx + t, 0, dz)), box((t, dy, dz), p=(dx - t, 0, dz)),  # sides
            box((dx + 0.01, dy + self.TOP_OVERHANG / 2, 0.012),
                p=(0, -self.TOP_OVERHANG / 2, 2 * dz + 0.012), color=DARK),          # overhanging top
            box((dx, dy, 0.005), p=(0, 0, 0.005)),                    # floor
        ]
        hx, hy, hz = self.DRAWER_HALF
        ho, hl = self.HANDLE_OFFSET, self.HANDLE_HALF_LENGTH
        upright = (math.cos(math.pi / 4), 0, -math.sin(math.pi / 4), 0)  # cylinder x axis -> z
        # drawer shapes in the joint frame: x out of the chest (chest -y), y along chest +x, z up
        drawer = [
            box((0.008, hx, hz)),                                             # front panel
            box((hy, hx, 0.004), p=(-hy, 0, -hz + 0.004)),                    # floor
            box((hy, 0.004, hz * 0.7), p=(-hy, hx - 0.004, -hz * 0.3)),       # sides
            box((hy, 0.004, hz * 0.7), p=(-hy, -hx + 0.004, -hz * 0.3)),
            cylinder(self.HANDLE_RADIUS, hl, p=(ho, 0, 0), q=upright, color=METAL),   # vertical bar handle
            box((ho / 2, 0.006, 0.006), p=(ho / 2, 0, hl - 0.006), color=METAL),     # handle posts
            box((ho / 2, 0.006, 0.006), p=(ho / 2, 0, -hl + 0.006), color=METAL),
        ]
        outward = (math.cos(-math.pi / 4), 0, 0, math.sin(-math.pi / 4))
        links = [Link(f"drawer_{name}", drawer, "prismatic", sapien.Pose(p=[0, -dy + 0.008, z], q=list(outward)),
                      (0.0, self.DRAWER_TRAVEL), friction=0.3, damping=2.0)
                 for name, z in zip(("bottom", "middle", "top"), self.DRAWER_HEIGHTS)]
        self.chest = build_articulated(self.scene, "chest", shell, links,
                                       initial_pose=sapien.Pose(p=[-0.07, 0.47, 0]))
        self.drawer_joint = self.chest.joints_map[f"drawer_{self.DRAWER}_joint"]
        self.observe_state(drawer_qpos=self.drawer_joint, chest_pose=self.chest)

    # -- episode ------------------------------------------------------------------------------
    def _initialize_episode(self, env_idx: torch.Tensor, options: dict):
        super()._initialize_episode(env_idx, options)
        pose, yaw = self._sample_table_pose(env_idx, self.SPAWN_XY, self.YAW_RANGE)
        self._place(self.chest, pose, qpos=torch.zeros(len(env_idx), self.chest.max_dof, device=self.device))
        self.chest_yaw = getattr(self, "chest_yaw", torch.zeros(self.num_envs, device=self.device))
        self.chest_yaw[env_idx] = yaw

    def evaluate(self) -> dict:
        opened = self.drawer_joint.qpos
        return dict(success=opened > self.OPEN_THRESHOLD, drawer_opening=opened)

    # -- demo ---------------------------------------------------------------------------------
    def _handle_frame(self) -> tuple[torch.Tensor, torch.Tensor]:
        """World position of the bottom handle's centre and the outward drawer normal, (N, 3) each."""
        q = self.chest.pose.q
        dy = self.CHEST_HALF[1]
        local = torch.tensor([0.0, -dy + 0.008 - self.HANDLE_OFFSET, self.DRAWER_HEIGHTS[0]], device=self.device)
        handle = self.chest.pose.p + rotate(q, local)
        handle = handle - rotate(q, torch.tensor([0.0, 1.0, 0.0], device=self.device)) * self.drawer_joint.qpos[:, None]
        return handle, rotate(q, torch.tensor([0.0, -1.0, 0.0], device=self.device))

    def demo_keyframes(self) -> list[Keyframe]:
        handle, out = self._handle_frame()
        up = torch.tensor([0.0, 0.0, 1.0], device=self.device).expand_as(out)
        grasp_q = tool_quat(-out, torch.cross(up, out, dim=-1))  # into the face, fingers close across the bar
        view_dir = out * math.cos(self.VIEW_ELEVATION) + up * math.sin(self.VIEW_ELEVATION)
        n = self.num_envs
        opened, closed = torch.ones(n, device=self.device), torch.zeros(n, device=self.device)
        waypoints = [
            ("pregrasp", handle + out * self.PREGRASP_DISTANCE, opened),
            ("grasp", handle, closed),
            ("pull", handle + out * self.PULL_DISTANCE, closed),
        ]
        return [Keyframe(name, pose7(p, grasp_q), grip, self.view_towards(handle, view_dir))
                for name, p, grip in waypoints]

