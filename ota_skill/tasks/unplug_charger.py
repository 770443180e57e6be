"""OTA-UnplugCharger-v1: RLBench ``unplug_charger`` (pull a charger out of a wall socket).

**Task Description.** A wall socket panel stands upright on the table with its socket facing
the robot (panel outward normal = world -x at zero yaw). A charger (a box body with a plug
block) is plugged into the socket's recess on the robot side. The robot grasps the charger
body from above and outside and pulls it straight out.

**Occlusion.** The ``front`` camera stands at the far end of the table and sees the back of
the panel: the panel (``PANEL_HALF``) is wide and tall enough that the charger, the socket
and most of the space in front of them are hidden behind it over the whole yaw range.
``overhead`` sees the charger's top next to the thin panel; the wrist sees the charger once
the hand faces the socket.

**Randomizations.** Panel centre uniform in ``SPAWN_XY``; yaw about z uniform in
``YAW_RANGE`` (RLBench's base_rotation_bounds, +-pi/4). RLBench spawns the base anywhere in
its workspace boundary; this port narrows it: the tall panel must stand beyond the Panda's
rest hand at any yaw (x >= 0.19 m; closer, its corner swings into the hand), the pitched
grasp must stay within reach and the straight path from the rest pose to the pre-grasp must
miss the panel's corner (wider in y it does not at large yaw).

**Variations.** One (RLBench has one).

**Success Conditions.** The charger's origin (the plug/body junction, on the panel face when
plugged in) has left ``SUCCESS_REGION``, a box in the socket frame around the plugged-in
position (RLBench: ``DetectedCondition(charger, charger_success, negated=True)``). Along the
outward axis (socket frame -x) it reaches 0.05 m out of the face, where the 0.026 m plug is
clear of the recess; the port chose these extents (RLBench's sensor lives in its .ttm). No
``NothingGrasped``: RLBench does not require it.

**Robot placement.** The robot base stands ``ROBOT_ADVANCE`` ahead of ManiSkill's table-top
position, towards the table centre, the rest of the scene (objects, fixed cameras, viewpoint sphere,
workspace) where it was, and the rest pose re-solved so that the hand rests where it did (the rule:
``ActiveCameraEnv.ROBOT_ADVANCE``; distances in the card's *Reach* section). The spawn ranges were
sized with the robot at ManiSkill's base: the rest hand they keep the objects clear of has not
moved. The farthest keyframe is the grasp of a panel at the far end of ``SPAWN_XY``; this task's
panel stands furthest out, so its robot stands furthest in.

**Differences from RLBench.** RLBench's socket and charger live in its binary scene file;
here the panel is built from boxes around a rectangular recess and the charger is a box body
with one plug block (no prongs), held in the recess by contact alone (0.5 mm clearance). The
demo grasps the charger from above and outside, pitched ``GRASP_PITCH`` below horizontal: a
level approach needs the Panda's wrist past its joint limits near zero yaw, and a vertical
one drives the hand's camera into the panel. The spawn region is narrowed (above) and the
success box is the port's choice.

**Demo keyframes.** pre-grasp above and in front of the charger; grasp its body (the tool
pitched ``GRASP_PITCH`` below horizontal, fingers closing horizontally across the body); pull
out by ``PULL_DISTANCE``. Demo viewpoints are computed: the ray from the
charger along the panel's face (``VIEW_AZIMUTH`` from the outward normal, to the panel's +y
side), tilted up by ``VIEW_ELEVATION``, meets the hemisphere. From the robot side (which the
grid leaves out anyway) the hand would hide the charger; side-on, the charger stands out of
the face in plain view. A scan of grid viewpoints over recorded demos gave this side the
lowest ROI entropy (the -y side and views nearer the normal scored worse).
"""

from __future__ import annotations

import math

import sapien
import torch
from mani_skill.utils.registration import register_env
from mani_skill.utils.structs.pose import Pose

from ota_skill.sim import ActiveCameraEnv, Keyframe
from ota_skill.sim.build import DARK, METAL, WHITE, box, build_body
from ota_skill.sim.poses import in_bounds, pose7, rotate, shifted, tool_quat


@register_env("OTA-UnplugCharger-v1", max_episode_steps=ActiveCameraEnv.MAX_STEPS)
class UnplugChargerEnv(ActiveCameraEnv):
    """Pull a charger out of a socket that faces the robot and is hidden from the front camera."""

    PANEL_HALF = (0.02, 0.13, 0.17)
    """Wall panel half sizes (m): thickness, width, height; it stands on the table."""
    SOCKET_HEIGHT = 0.10
    """Height of the socket recess centre above the table (m)."""
    FOOT_HALF = (0.07, 0.10, 0.008)
    """Half sizes of the panel's foot on the table (m)."""
    FACE_PLATE_HALF = 0.035
    """Half side of the white face plate around the socket (m, visual only)."""
    RECESS_DEPTH = 0.03
    """Depth of the socket recess into the panel face (m)."""
    PLUG_HALF = (0.013, 0.012, 0.008)
    """Plug block half sizes (m): depth into the socket, width, height."""
    PLUG_CLEARANCE = 0.0005
    """Gap between plug and recess walls on each side (m)."""
    BODY_HALF = (0.03, 0.02, 0.02)
    """Charger body half sizes (m): depth out of the socket, width (the grasp axis), height."""
    BODY_GAP = 0.0005
    """Gap between the charger body and the panel face when plugged in (m)."""
    CHARGER_DENSITY = 300.0
    """Charger density (kg/m^3): about 30 g."""
    GRASP_OUT = 0.035
    """Grasp point: this far out of the panel face, on the body's axis (m)."""
    GRASP_PITCH = math.radians(60.0)
    """The grasp approaches the socket from above and outside, this far below horizontal (rad): a level
    approach needs the Panda's wrist past its limits near zero yaw, a vertical one hits the panel."""
    ROBOT_ADVANCE = 0.18
    """How far the robot base stands ahead of ManiSkill's (m; the rule: ``ActiveCameraEnv.ROBOT_ADVANCE``)."""
    SPAWN_XY = ((0.19, -0.12), (0.25, 0.12))
    """(low, high) of the panel centre (x, y) (m)."""
    YAW_RANGE = (-math.pi / 4, math.pi / 4)
    """(low, high) of the panel yaw about z (rad), RLBench's base_rotation_bounds."""
    SUCCESS_REGION = ((-0.05, -0.05, -0.05), (0.05, 0.05, 0.05))
    """(low, high) of the box around the plugged-in charger origin, socket frame (x into the panel) (m)."""
    PREGRASP_DISTANCE = 0.08
    """Pre-grasp stand-off back along the approach from the grasp point (m)."""
    PULL_DISTANCE = 0.10
    """How far the demo pulls the charger out (m)."""
    VIEW_AZIMUTH = math.radians(90.0)
    """Demo view ray's turn from the socket's outward normal towards the panel's +y side (rad)."""
    VIEW_ELEVATION = math.radians(40.0)
    """Upward tilt of the demo view ray (rad)."""

    # -- scene --------------------------------------------------------------------------------
    def _load_scene(self, options: dict):
        px, py, pz = self.PANEL_HALF
        cl = self.PLUG_CLEARANCE
        rx, ry, rz = self.RECESS_DEPTH / 2, self.PLUG_HALF[1] + cl, self.PLUG_HALF[2] + cl
        h, face = self.SOCKET_HEIGHT, -px
        # panel frame: origin on the table under the panel centre, x into the panel (the socket faces -x)
        side = (py - ry) / 2
        below, above = (h - rz) / 2, (2 * pz - h - rz) / 2
        panel = [
            box((px, side, pz), p=(0, ry + side, pz)), box((px, side, pz), p=(0, -ry - side, pz)),
            box((px, ry, below), p=(0, 0, below)), box((px, ry, above), p=(0, 0, h + rz + above)),
            box((px - rx, ry, rz), p=(face + 2 * rx + (px - rx), 0, h)),          # recess bottom
            box((0.002, self.FACE_PLATE_HALF, self.FACE_PLATE_HALF), p=(face - 0.002, 0, h), color=WHITE,
                collision=False),                                                 # face plate
            box(self.FOOT_HALF, p=(0, 0, self.FOOT_HALF[2]), color=DARK),          # foot
        ]
        self.panel = build_body(self.scene, "socket_panel", panel, body_type="kinematic")
        bx, by, bz = self.BODY_HALF
        lx, ly, lz = self.PLUG_HALF
        # charger frame: origin on the panel face at the socket centre when plugged in, same axes as the panel
        charger = [box((bx, by, bz), p=(-self.BODY_GAP - bx, 0, 0), color=DARK),
                   box((lx, ly, lz), p=(lx, 0, 0), color=METAL)]
        self.charger = build_body(self.scene, "charger", charger, density=self.CHARGER_DENSITY,
                                  initial_pose=sapien.Pose(p=[face, 0, h]))
        self.observe_state(charger_pose=self.charger, panel_pose=self.panel)

    # -- episode ------------------------------------------------------------------------------
    def _initialize_episode(self, env_idx: torch.Tensor, options: dict):
        super()._initialize_episode(env_idx, options)
        panel, _ = self._sample_table_pose(env_idx, self.SPAWN_XY, self.YAW_RANGE)
        self._place(self.panel, panel)
        self._place(self.charger, self._plugged_frame(panel))

    def _plugged_frame(self, panel: Pose | None = None) -> Pose:
        """World pose of the plugged-in charger origin (on the panel face, socket axes) for a panel pose
        (default: where the panel is), (N,)."""
        return shifted(self.panel.pose if panel is None else panel, (-self.PANEL_HALF[0], 0.0, self.SOCKET_HEIGHT))

    def evaluate(self) -> dict:
        offset = (self._plugged_frame().inv() * self.charger.pose).p
        in_socket = in_bounds(offset, self.SUCCESS_REGION)
        return dict(success=~in_socket, charger_in_socket=in_socket, pulled_out=-offset[:, 0])

    # -- demo ---------------------------------------------------------------------------------
    def demo_keyframes(self) -> list[Keyframe]:
        frame = self._plugged_frame()
        out = rotate(frame.q, torch.tensor([-1.0, 0.0, 0.0], device=self.device))
        across = rotate(frame.q, torch.tensor([0.0, 1.0, 0.0], device=self.device))
        up = torch.tensor([0.0, 0.0, 1.0], device=self.device).expand_as(out)
        grasp = frame.p + out * self.GRASP_OUT
        approach = -out * math.cos(self.GRASP_PITCH) - up * math.sin(self.GRASP_PITCH)
        grasp_q = tool_quat(approach, across)  # fingers close across the body's width
        level = out * math.cos(self.VIEW_AZIMUTH) + across * math.sin(self.VIEW_AZIMUTH)
        view = self.view_towards(grasp, level * math.cos(self.VIEW_ELEVATION) + up * math.sin(self.VIEW_ELEVATION))
        n = self.num_envs
        opened, closed = torch.ones(n, device=self.device), torch.zeros(n, device=self.device)
        waypoints = [
            ("pregrasp", grasp - approach * self.PREGRASP_DISTANCE, opened),
            ("grasp", grasp, closed),
            ("pull", grasp + out * self.PULL_DISTANCE, closed),
        ]
        return [Keyframe(name, pose7(p, grasp_q), grip, view) for name, p, grip in waypoints]
