"""OTA-BasketballInHoop-v1: RLBench ``basketball_in_hoop`` (drop a ball through a hoop).

**Task Description.** A small basketball stand is on the table: a post and a base behind a
wide backboard that faces the robot (board normal = world -x at zero yaw), a ring on a
bracket on the board's robot side and a net under the ring. A ball (with a small flat base
so it does not roll) lies on the table in front of the board. The robot grasps the ball from
above, carries it over the ring and lets go; the ball falls through the ring into the net.

**Occlusion.** The ``front`` camera stands at the far end of the table and sees the back of
the board: the ring, the net, the ball and most of the space above them lie in the board's
shadow (``BOARD_HALF``: its top, 0.44 m above the table, is above the release pose; at the
extreme yaw a pixel of the ball may show past the board's edge). ``overhead`` looks down into the ring and onto
the ball; the wrist looks down at the ball and then through the ring.

**Randomizations.** Stand position (on the table under the board) uniform in ``SPAWN_XY``; yaw about z
uniform in ``YAW_RANGE`` (RLBench's base_rotation_bounds, +-pi/4). The ball sits at the fixed
offset ``BALL_OUT`` in front of the board, as it is part of RLBench's task base. RLBench
samples the base anywhere in its workspace boundary; this port narrows it so the board
stays clear of the Panda's rest pose (closer in, its corner swings into the hand at large
yaw; this also bounds the board's width) and the release pose above the ring stays within
reach (further out, IK fails).

**Variations.** One (RLBench has one).

**Success Conditions.** The ball's centre lies in ``SUCCESS_REGION``, a box in the ring's
frame (origin at the ring centre, axes of the stand). RLBench (as read by RoboVerse) uses
+-0.025 m in x/y and -0.05..+0.10 m in z around its hoop. This port keeps +-0.025 m in x/y
(the ring's inner radius less the ball's is 0.024 m: the box covers the whole inside of the
ring) and moves z to -0.08..0 m, the region under the ring where the net holds the ball
(about 0.025 m below the ring), so a ball still held above the ring does not count. RLBench
checks its sensor every simulation step, so a ball passing through counts; success here is
evaluated after each act step, which is why the net's bottom opening is narrower than the
ball and keeps it there. No ``NothingGrasped``: RLBench does not require it.

**Robot placement.** The robot base stands ``ROBOT_ADVANCE`` ahead of ManiSkill's table-top
position, towards the table centre, the rest of the scene (objects, fixed cameras, viewpoint sphere,
workspace) where it was, and the rest pose re-solved so that the hand rests where it did (the rule:
``ActiveCameraEnv.ROBOT_ADVANCE``; distances in the card's *Reach* section). The spawn ranges were
sized with the robot at ManiSkill's base: the rest hand they keep the objects clear of has not
moved. The farthest keyframe is the release over the ring of a stand at the far end of ``SPAWN_XY``.

**Differences from RLBench.** RLBench's hoop and ball live in its binary scene file; here
the stand is built from boxes, the ring from ``RING_SEGMENTS`` straight rods and the net from
as many slats forming a funnel that catches the ball (a real net lets it through: see the
success paragraph). The ball is a 4 cm sphere with a small flat base so it neither rolls nor
needs a dip in the table. The success box's z range is moved below the ring and the spawn
region narrowed (above).

**Demo keyframes.** above the ball; grasp (close); lift; over the ring (release: open);
retreat towards the robot. The tool points down with the fingers closing parallel to the board
throughout. Demo viewpoints are computed: the ray from the ring along the board's outward
normal, tilted up by ``VIEW_ELEVATION``, meets the hemisphere (clipped to the grid).
"""

from __future__ import annotations

import math

import sapien
import torch
from mani_skill.utils.registration import register_env
from mani_skill.utils.structs.pose import Pose

from ota_skill.sim import ActiveCameraEnv, Keyframe
from ota_skill.sim.build import DARK, METAL, RED, WHITE, box, build_body, sphere
from ota_skill.sim.poses import in_bounds, pose7, rotate, shifted, tool_quat


@register_env("OTA-BasketballInHoop-v1", max_episode_steps=ActiveCameraEnv.MAX_STEPS)
class BasketballInHoopEnv(ActiveCameraEnv):
    """Drop a ball through a ring that hangs on the robot side of a backboard."""

    BOARD_HALF = (0.01, 0.17, 0.19)
    """Backboard half sizes (m): thickness, width, height."""
    BOARD_BOTTOM = 0.06
    """Height of the board's lower edge above the table (m)."""
    POST_HALF = 0.015
    """Half side of the square post behind the board (m)."""
    BASE_HALF = (0.06, 0.09, 0.01)
    """Half sizes of the stand's base plate behind the board (m)."""
    RING_RADIUS = 0.048
    """Ring radius to the centre of its rod (m): a 9 cm hoop for a 4 cm ball."""
    RING_ROD = 0.004
    """Half thickness of the ring's rod (m)."""
    RING_SEGMENTS = 16
    """Straight segments approximating the ring (and staves of the net)."""
    RING_HEIGHT = 0.20
    """Height of the ring above the table (m)."""
    BRACKET = 0.02
    """Gap between the board's face and the ring's back (m), bridged by a bracket."""
    NET_DEPTH, NET_BOTTOM_RADIUS = 0.05, 0.012
    """Net: depth under the ring and radius of its bottom opening (m); the opening is narrower than the ball."""
    NET_STAVE_HALF_THICKNESS, NET_STAVE_FILL = 0.001, 0.75
    """Net staves: half thickness (m) and width as a fraction of a ring segment (gaps narrower than the ball)."""
    BALL_RADIUS = 0.02
    """Ball radius (m)."""
    BALL_FOOT_HALF = (0.01, 0.01, 0.002)
    """Half sizes of the small flat base under the ball (m): it keeps the ball from rolling."""
    BALL_FOOT_BELOW = 0.001
    """How far the flat base reaches below the sphere (m)."""
    BALL_COLOR = (0.85, 0.4, 0.1, 1.0)
    """Ball colour (rgba)."""
    BALL_DENSITY = 300.0
    """Ball density (kg/m^3): about 10 g."""
    BALL_OUT = 0.21
    """Ball centre distance in front of the board's centre plane (m)."""
    ROBOT_ADVANCE = 0.11
    """How far the robot base stands ahead of ManiSkill's (m; the rule: ``ActiveCameraEnv.ROBOT_ADVANCE``)."""
    SPAWN_XY = ((0.20, -0.10), (0.235, 0.10))
    """(low, high) of the stand position (x, y) (m)."""
    YAW_RANGE = (-math.pi / 4, math.pi / 4)
    """(low, high) of the stand yaw about z (rad), RLBench's base_rotation_bounds."""
    SUCCESS_REGION = ((-0.025, -0.025, -0.08), (0.025, 0.025, 0.0))
    """(low, high) of the box the ball centre must be in, ring frame (m)."""
    PREGRASP_HEIGHT = 0.20
    """Pre-grasp height above the ball's centre (m)."""
    RELEASE_CLEARANCE = 0.025
    """Gap between the held ball's bottom and the ring's top at release (m)."""
    LIFT_HEIGHT = 0.06
    """Extra height above the release pose when the ball is lifted (m)."""
    RETREAT = 0.08
    """Retreat after the release, level and away from the board (m)."""
    VIEW_ELEVATION = math.radians(55.0)
    """Upward tilt of the demo view ray from the board's outward normal (rad)."""

    # -- scene --------------------------------------------------------------------------------
    def _load_scene(self, options: dict):
        bx, by, bz = self.BOARD_HALF
        board_z = self.BOARD_BOTTOM + bz
        post_x = bx + self.POST_HALF
        # stand frame: origin on the table under the board's centre, x away from the robot (through the board)
        stand = [
            box((bx, by, bz), p=(0, 0, board_z), color=WHITE),
            box((0.001, by / 3, bz / 3), p=(-bx, 0, self.RING_HEIGHT + bz / 3), color=RED, collision=False),  # target square
            box((self.POST_HALF, self.POST_HALF, board_z / 2), p=(post_x, 0, board_z / 2), color=METAL),
            box(self.BASE_HALF, p=(post_x, 0, self.BASE_HALF[2]), color=DARK),
            box((self.BRACKET / 2 + self.RING_ROD, 0.01, self.RING_ROD),
                p=(-bx - self.BRACKET / 2, 0, self.RING_HEIGHT), color=RED),
        ]
        centre = (-self.ring_offset(), 0.0, self.RING_HEIGHT)
        n, r = self.RING_SEGMENTS, self.RING_RADIUS
        half_chord = r * math.tan(math.pi / n) + self.RING_ROD
        top_in, bottom_in = r - self.RING_ROD, self.NET_BOTTOM_RADIUS
        slope = math.atan2(top_in - bottom_in, self.NET_DEPTH)
        stave_half, mid = math.hypot(top_in - bottom_in, self.NET_DEPTH) / 2, (top_in + bottom_in) / 2
        lean = sapien.Pose(q=[math.cos(slope / 2), 0.0, math.sin(slope / 2), 0.0])  # about the stave's width
        for k in range(n):
            a = 2 * math.pi * k / n
            c, s = math.cos(a), math.sin(a)
            yaw = sapien.Pose(q=[math.cos(a / 2), 0.0, 0.0, math.sin(a / 2)])  # local x radial, y tangential
            stand.append(box((self.RING_ROD, half_chord, self.RING_ROD),
                             p=(centre[0] + r * c, centre[1] + r * s, centre[2]), q=yaw.q, color=RED))
            # net stave: a slat leaning inwards from the ring down to the bottom opening
            stand.append(box((self.NET_STAVE_HALF_THICKNESS, half_chord * self.NET_STAVE_FILL, stave_half),
                             p=(centre[0] + mid * c, centre[1] + mid * s, centre[2] - self.NET_DEPTH / 2),
                             q=(yaw * lean).q, color=WHITE))
        self.stand = build_body(self.scene, "hoop_stand", stand, body_type="kinematic")
        fx, fy, fz = self.BALL_FOOT_HALF
        ball = [sphere(self.BALL_RADIUS, color=self.BALL_COLOR),
                box((fx, fy, fz), p=(0, 0, -self.ball_height() + fz), color=DARK)]
        self.ball = build_body(self.scene, "ball", ball, density=self.BALL_DENSITY,
                               initial_pose=sapien.Pose(p=[-self.BALL_OUT, 0, self.ball_height()]))
        self.observe_state(ball_pose=self.ball, stand_pose=self.stand)

    def ring_offset(self) -> float:
        """Distance of the ring centre in front of the board's centre plane (m)."""
        return self.BOARD_HALF[0] + self.BRACKET + self.RING_RADIUS

    def ball_height(self) -> float:
        """Height of the resting ball's centre above the table (m)."""
        return self.BALL_RADIUS + self.BALL_FOOT_BELOW

    # -- episode ------------------------------------------------------------------------------
    def _initialize_episode(self, env_idx: torch.Tensor, options: dict):
        super()._initialize_episode(env_idx, options)
        stand, _ = self._sample_table_pose(env_idx, self.SPAWN_XY, self.YAW_RANGE)
        self._place(self.stand, stand)
        self._place(self.ball, shifted(stand, (-self.BALL_OUT, 0.0, self.ball_height())))

    def _ring_frame(self) -> Pose:
        """World pose of the ring centre (stand axes), (N,)."""
        return shifted(self.stand.pose, (-self.ring_offset(), 0.0, self.RING_HEIGHT))

    def evaluate(self) -> dict:
        offset = (self._ring_frame().inv() * self.ball.pose).p
        return dict(success=in_bounds(offset, self.SUCCESS_REGION), ball_height_to_ring=offset[:, 2])

    # -- demo ---------------------------------------------------------------------------------
    def demo_keyframes(self) -> list[Keyframe]:
        ring = self._ring_frame()
        out = rotate(ring.q, torch.tensor([-1.0, 0.0, 0.0], device=self.device))
        along = rotate(ring.q, torch.tensor([0.0, 1.0, 0.0], device=self.device))
        up = torch.tensor([0.0, 0.0, 1.0], device=self.device).expand_as(out)
        down_q = tool_quat(-up, along)  # fingers close parallel to the board
        ball = self.ball.pose.p
        release = ring.p + up * (self.RING_ROD + self.RELEASE_CLEARANCE + self.BALL_RADIUS)
        view = self.view_towards(ring.p, out * math.cos(self.VIEW_ELEVATION) + up * math.sin(self.VIEW_ELEVATION))
        n = self.num_envs
        opened, closed = torch.ones(n, device=self.device), torch.zeros(n, device=self.device)
        waypoints = [
            ("pregrasp", ball + up * self.PREGRASP_HEIGHT, opened),
            ("grasp", ball, closed),
            ("lift", torch.cat([ball[:, :2], release[:, 2:] + self.LIFT_HEIGHT], -1), closed),
            ("release", release, opened),
            ("retreat", release + out * self.RETREAT, opened),
        ]
        return [Keyframe(name, pose7(p, down_q), grip, view) for name, p, grip in waypoints]
