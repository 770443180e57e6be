"""OTA-PutRubbishInBin-v1: RLBench ``put_rubbish_in_bin`` (throw a crumpled paper ball into a bin).

**Task Description.** A ball of crumpled paper (the rubbish) and two tomatoes lie in a row on
the table at one end of the task's base, a low open bin stands at the other end. The robot
picks the rubbish up from above, lifts it, carries it over the bin and lets it drop in.

**Occlusion.** The ``wrist`` looks along the fingers, down at the row while the hand picks
the rubbish up and lifts it, and sees little of the scene around it: the bin, ``BIN_OFFSET``
away from the row, is out of its view until the hand is over it, and the pick starts from the
rest pose, whose view of the table seldom holds the rubbish. ``front`` and ``overhead`` see
the open table, the row and the inside of the low bin.

**Randomizations.** Task base position uniform in ``SPAWN_XY``, yaw uniform in ``YAW_RANGE``
(RLBench's default +-pi); the layout in the base frame is fixed, as RLBench's. As RLBench's
``init_episode``, the rubbish swaps places with tomato 1, with tomato 2, or stays, 1/3 each
(``SLOTS``: the rubbish's, tomato 1's and tomato 2's home positions).

**Variations.** One (RLBench has one).

**Success Conditions.** The rubbish's centre lies in ``SUCCESS_REGION``, a box in the bin's
frame filling its inside (RLBench's ``success`` proximity sensor in the bin). No
``NothingGrasped``: RLBench does not require it.

**Robot placement.** The robot base stands ``ROBOT_ADVANCE`` ahead of ManiSkill's table-top
position, towards the table centre, the rest of the scene (objects, fixed cameras, viewpoint sphere,
workspace) where it was, and the rest pose re-solved so that the hand rests where it did (the rule:
``ActiveCameraEnv.ROBOT_ADVANCE``; distances in the card's *Reach* section). The spawn ranges were
sized with the robot at ManiSkill's base: the rest hand they keep the objects clear of has not
moved. The farthest keyframe is the grasp of the rubbish on the far side of the task base; the
nearest, the release over a bin turned towards the robot.

**Differences from RLBench.** RLBench's objects are meshes in its binary scene file; here the
rubbish is a cluster of boxes (a core the fingers close on, lumps on the faces they do not
touch), a tomato is a 6 cm sphere on a small flat base so it does not roll, and the bin an
open box of five slabs. RLBench samples the base anywhere in its workspace boundary; this
port keeps the base near the workspace centre so that at every yaw the whole layout stays
within the Panda's reach, and the bin lower than the hand at rest (``BIN_HALF``), which the
bin passes under at some yaws.

**Demo keyframes.** grasp (straight from the rest pose down onto the rubbish, fingers closing
across the row so they miss the tomatoes; close); lift; over the bin (open: the rubbish
drops in). The tool points down throughout; there is no pre-grasp above the rubbish, as the
straight line from the rest pose comes down clear of the tomatoes. Demo viewpoints are
computed per waypoint: the ray from the waypoint along ``VIEW_RAYS[name]`` (azimuth,
elevation) meets the hemisphere; the rays are the lowest-ROI-entropy choice of a coarse sweep
(12 azimuths x 3 elevations, four seeds).
"""

from __future__ import annotations

import math

import sapien
import torch
from mani_skill.utils.registration import register_env

from ota_skill.sim import ActiveCameraEnv, Keyframe
from ota_skill.sim.build import DARK, RED, WHITE, box, build_body, cylinder, sphere
from ota_skill.sim.poses import in_bounds, pose7, rotate, shifted, to_local, tool_quat

PAPER = (0.85, 0.85, 0.78, 1.0)
"""Colour of the crumpled paper (rgba)."""
STALK = (0.2, 0.5, 0.15, 1.0)
"""Colour of a tomato's base (rgba)."""


@register_env("OTA-PutRubbishInBin-v1", max_episode_steps=ActiveCameraEnv.MAX_STEPS)
class PutRubbishInBinEnv(ActiveCameraEnv):
    """Pick up the rubbish next to two tomatoes and drop it into the bin."""

    RUBBISH_CORE_HALF = (0.018, 0.018, 0.016)
    """Half sizes of the rubbish's core box (m): the fingers close on its x faces, across the row."""
    RUBBISH_DENSITY = 200.0
    """Density of the rubbish (kg/m^3): paper."""
    TOMATO_RADIUS = 0.03
    """Radius of a tomato (m)."""
    TOMATO_BASE = (0.016, 0.004)
    """Radius and half height of a tomato's flat base (m)."""
    BIN_HALF = (0.08, 0.08, 0.06)
    """Bin outer half sizes (m); its top (0.12 m) stays under the Panda's fingers at rest (0.17 m)."""
    BIN_WALL = 0.006
    """Thickness of the bin's floor and walls (m)."""
    BIN_OFFSET = (0.15, 0.0)
    """Bin centre in the task base frame (m)."""
    SLOTS = ((-0.12, 0.0), (-0.12, -0.09), (-0.12, 0.09))
    """Home positions (x, y) of the rubbish, tomato 1 and tomato 2 in the task base frame (m)."""
    ROBOT_ADVANCE = 0.15
    """How far the robot base stands ahead of ManiSkill's (m; the rule: ``ActiveCameraEnv.ROBOT_ADVANCE``)."""
    SPAWN_XY = ((-0.05, -0.03), (-0.01, 0.03))
    """(low, high) of the task base position (x, y) (m)."""
    YAW_RANGE = (-math.pi, math.pi)
    """(low, high) of the task base yaw about z (rad), RLBench's default."""
    SUCCESS_REGION = ((-0.074, -0.074, 0.0), (0.074, 0.074, 0.12))
    """Success box (low, high) for the rubbish centre in the bin's frame (origin on the table) (m)."""
    LIFT_HEIGHT = 0.22
    """Tool height of the lift and of the release over the bin (m)."""
    GRASP_DEPTH = 0.004
    """How far below the rubbish core's centre the tool point goes (m)."""
    VIEW_RAYS = dict(grasp=(math.radians(150.0), math.radians(30.0)),
                     lift=(0.0, math.radians(70.0)), release=(0.0, math.radians(70.0)))
    """Demo view ray of each waypoint as (azimuth from world +x, elevation) (rad): low from the robot's
    left onto the row for the grasp, steeply from above for the lift and over the bin."""

    # -- scene --------------------------------------------------------------------------------
    def _load_scene(self, options: dict):
        cx, cy, cz = self.RUBBISH_CORE_HALF
        tilt = (math.cos(math.pi / 8), 0.0, math.sin(math.pi / 8), 0.0)  # lumps turned about y
        turn = (math.cos(math.pi / 8), 0.0, 0.0, math.sin(math.pi / 8))  # and about z
        rubbish = [
            box((cx, cy, cz), color=PAPER),
            box((0.009, 0.011, 0.011), p=(0.002, cy, 0.002), q=tilt, color=PAPER),    # lumps on the y faces
            box((0.008, 0.010, 0.010), p=(-0.003, -cy, -0.003), q=turn, color=PAPER),
            box((0.011, 0.012, 0.006), p=(-0.002, 0.003, cz), q=turn, color=PAPER),    # and on top
        ]
        self.rubbish = build_body(self.scene, "rubbish", rubbish, density=self.RUBBISH_DENSITY,
                                  initial_pose=sapien.Pose(p=[-0.1, 0, cz]))
        r, (br, bh) = self.TOMATO_RADIUS, self.TOMATO_BASE
        upright = (math.cos(math.pi / 4), 0.0, -math.sin(math.pi / 4), 0.0)  # cylinder x axis -> z
        tomato = [sphere(r, p=(0, 0, r + bh), color=RED), cylinder(br, bh, p=(0, 0, bh), q=upright, color=STALK)]
        self.tomatoes = [build_body(self.scene, f"tomato{i + 1}", tomato, density=600.0,
                                    initial_pose=sapien.Pose(p=[-0.1, 0.1 * (i + 1), 0]))
                         for i in range(2)]
        hx, hy, hz = self.BIN_HALF
        w = self.BIN_WALL
        walls = [
            box((hx, hy, w / 2), p=(0, 0, w / 2), color=DARK),                        # floor
            box((w / 2, hy, hz), p=(hx - w / 2, 0, hz), color=WHITE), box((w / 2, hy, hz), p=(-hx + w / 2, 0, hz), color=WHITE),
            box((hx, w / 2, hz), p=(0, hy - w / 2, hz), color=WHITE), box((hx, w / 2, hz), p=(0, -hy + w / 2, hz), color=WHITE),
        ]
        self.bin = build_body(self.scene, "bin", walls, body_type="kinematic", initial_pose=sapien.Pose(p=[0.15, 0, 0]))
        self.observe_state(rubbish_pose=self.rubbish, bin_pose=self.bin, tomato_poses=self.tomatoes)

    # -- episode ------------------------------------------------------------------------------
    def _initialize_episode(self, env_idx: torch.Tensor, options: dict):
        super()._initialize_episode(env_idx, options)
        with torch.device(self.device):
            base, _ = self._sample_table_pose(env_idx, self.SPAWN_XY, self.YAW_RANGE)
            slots = torch.tensor([[*s, 0.0] for s in self.SLOTS])
            # RLBench: the rubbish swaps with tomato 1, with tomato 2, or stays (1/3 each)
            swap = (self._sample(env_idx, 0.0, 3.0) // 1).clamp(max=2).long()
            order = torch.stack([torch.tensor([0, 1, 2]), torch.tensor([1, 0, 2]), torch.tensor([2, 1, 0])])[swap]
            lift = torch.tensor([0.0, 0.0, self.RUBBISH_CORE_HALF[2]])
            bodies = [(self.rubbish, lift), (self.tomatoes[0], torch.zeros(3)), (self.tomatoes[1], torch.zeros(3))]
            for k, (body, dz) in enumerate(bodies):
                self._place(body, shifted(base, slots[order[:, k]] + dz))
            self._place(self.bin, shifted(base, (*self.BIN_OFFSET, 0.0)))

    def evaluate(self) -> dict:
        in_bin = in_bounds(to_local(self.bin.pose, self.rubbish.pose.p), self.SUCCESS_REGION)
        return dict(success=in_bin, rubbish_in_bin=in_bin)

    # -- demo ---------------------------------------------------------------------------------
    def demo_keyframes(self) -> list[Keyframe]:
        dev = self.device
        rubbish, bin_p = self.rubbish.pose, self.bin.pose.p
        down = torch.tensor([0.0, 0.0, -1.0], device=dev).expand(self.num_envs, 3)
        across = rotate(rubbish.q, torch.tensor([1.0, 0.0, 0.0], device=dev))  # across the row, onto the core's x faces
        grasp_q = tool_quat(down, across)
        grasp = rubbish.p - torch.tensor([0.0, 0.0, self.GRASP_DEPTH], device=dev)
        lift = grasp.clone()
        lift[:, 2] = self.LIFT_HEIGHT
        over_bin = bin_p.clone()
        over_bin[:, 2] = self.LIFT_HEIGHT
        n = self.num_envs
        opened, closed = torch.ones(n, device=dev), torch.zeros(n, device=dev)
        waypoints = [("grasp", grasp, closed), ("lift", lift, closed), ("release", over_bin, opened)]
        return [Keyframe(name, pose7(p, grasp_q), grip, self.view_towards(p, self._view_ray(name))) for name, p, grip in waypoints]

    def _view_ray(self, name: str) -> torch.Tensor:
        """Unit direction (N, 3) of a waypoint's demo view ray from ``VIEW_RAYS``."""
        az, el = self.VIEW_RAYS[name]
        ray = torch.tensor([math.cos(az) * math.cos(el), math.sin(az) * math.cos(el), math.sin(el)], device=self.device)
        return ray.expand(self.num_envs, 3)
