"""The act phase's executor: a gripper target pose -> a joint path -> control steps.

RLBench's ``EndEffectorPoseViaPlanning`` (collision checking off, as the paper and the released
stack) raises an invalid action when the target lies outside the workspace or no path is found,
and otherwise runs the path whatever it meets. Here a target below the table top comes back
``OUT_OF_WORKSPACE`` and a target without an inverse-kinematics solution (Pinocchio on the CPU,
batched damped least squares on the GPU) ``IK_FAILED``, both without moving the arm: the
**invalid** statuses (`INVALID`), the paper's execution failures (EF). A valid target is followed
along the straight Cartesian line from the current tool pose (sub-targets solved by IK, each
seeded by the previous one; joint-space interpolation where a sub-target has no solution),
densified so no joint moves more than ``max_joint_step`` per control step, then held to let the
PD controller settle. The gripper acts after the arm has arrived. A valid target the tool did not
reach within the tolerance (the motion was blocked by contact, or ran out of steps) is
``NOT_REACHED``: recorded, but not a failure (the env's strict mode makes it one).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import TYPE_CHECKING

import numpy as np
import torch
from mani_skill.agents.controllers.utils.kinematics import Kinematics
from mani_skill.utils.geometry.rotation_conversions import matrix_to_quaternion, quaternion_multiply
from mani_skill.utils.structs.pose import Pose

if TYPE_CHECKING:
    from .active_env import ActiveCameraEnv

ARM_DOF = 7
"""Panda arm joints (the two finger joints are driven by the gripper controller)."""


IK_SEED_OFFSETS = (
    [0, 0, 0, 0, 0, 0, 0],
    [0, 0, 0, 0, 0, 0, math.pi / 2], [0, 0, 0, 0, 0, 0, -math.pi / 2],
    [0, 0, 0, 0, math.pi / 2, 0, 0], [0, 0, 0, 0, -math.pi / 2, 0, 0],
    [0.5, 0, 0, 0.5, 0, -0.5, 0], [-0.5, 0, 0, 0.5, 0, -0.5, 0],
)
"""Offsets from the rest pose (rad) of the extra CPU IK seeds, tried in order after the current joints
(Pinocchio's solver ignores joint limits, so a local solution can fall outside them)."""


class Status(IntEnum):
    """Outcome of one act phase, per environment."""

    REACHED = 0
    IK_FAILED = 1
    NOT_REACHED = 2
    OUT_OF_WORKSPACE = 3


INVALID = (Status.IK_FAILED, Status.OUT_OF_WORKSPACE)
"""Statuses of an invalid action (RLBench's ``InvalidActionError``): the arm did not move; the episode ends."""


def is_invalid(status: torch.Tensor) -> torch.Tensor:
    """Whether each status code (N,) is an invalid action (`INVALID`)."""
    return (status == Status.IK_FAILED) | (status == Status.OUT_OF_WORKSPACE)


@dataclass(frozen=True)
class ExecutorConfig:
    """How a gripper target becomes control steps."""

    max_joint_step: float = 0.04
    """Largest change of any joint target per control step (rad); 0.8 rad/s at 20 Hz."""
    cartesian_step: float = 0.02
    """Spacing of the Cartesian sub-targets along the straight line (m)."""
    cartesian_step_rot: float = math.radians(10.0)
    """Rotation between consecutive Cartesian sub-targets (rad)."""
    settle_steps: int = 25
    """Most control steps spent holding the final joint target to let the arm converge."""
    gripper_steps: int = 12
    """Control steps given to the gripper to open or close."""
    max_control_steps: int = 400
    """Bound on the control steps of one act phase, path and settling included."""
    pos_tolerance: float = 0.01
    """Tool position error under which a target counts as reached (m)."""
    rot_tolerance: float = math.radians(5.0)
    """Tool rotation error under which a target counts as reached (rad)."""
    ik_iterations: int = 100
    """Iterations of the IK solver per target."""
    min_height: float = 0.0
    """Lowest valid tool target (m, world z): the table top. RLBench's workspace starts at the table surface."""


def rotation_error(q1: torch.Tensor, q2: torch.Tensor) -> torch.Tensor:
    """Angle (rad) between two batches of wxyz quaternions, (N, 4) -> (N,)."""
    dot = (q1 * q2).sum(-1).abs().clamp(max=1.0)
    return 2.0 * torch.acos(dot)


def flip_about_tool_axis(pose: Pose) -> Pose:
    """The same tool pose turned by pi about its approach (z) axis: the symmetric grasp."""
    turn = torch.tensor([0.0, 0.0, 0.0, 1.0], device=pose.device).expand(len(pose.q), 4)
    return Pose.create_from_pq(pose.p, quaternion_multiply(pose.q, turn))


def slerp(q0: torch.Tensor, q1: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
    """Spherical interpolation of (N, 4) wxyz quaternions at fractions t (N,)."""
    dot = (q0 * q1).sum(-1, keepdim=True)
    q1 = torch.where(dot < 0, -q1, q1)
    dot = dot.abs().clamp(max=1.0)
    omega = torch.acos(dot)
    t = t[:, None]
    small = omega < 1e-4
    s = torch.sin(omega).clamp(min=1e-8)
    w0 = torch.where(small, 1 - t, torch.sin((1 - t) * omega) / s)
    w1 = torch.where(small, t, torch.sin(t * omega) / s)
    q = w0 * q0 + w1 * q1
    return q / q.norm(dim=-1, keepdim=True)


class Executor:
    """Drives the arm of an ActiveCameraEnv to gripper targets; one status per environment."""

    def __init__(self, env: ActiveCameraEnv, config: ExecutorConfig = ExecutorConfig()):
        self.env, self.cfg = env, config
        agent = env.agent
        self.robot = agent.robot
        arm_idx = torch.arange(ARM_DOF, device=env.device, dtype=torch.int32)
        self.kin = Kinematics(agent.urdf_path, agent.ee_link_name, self.robot, arm_idx)
        limits = self.robot.get_qlimits()[0, :ARM_DOF].to(env.device)
        self.q_low, self.q_high = limits[:, 0], limits[:, 1]
        rest = agent.keyframes["rest"].qpos
        self.extra_seeds = [rest + np.array(d + [0.0, 0.0]) for d in IK_SEED_OFFSETS]

    # -- inverse kinematics -----------------------------------------------------------------
    def to_base(self, pose: Pose) -> Pose:
        """World-frame tool pose -> robot-base frame (the IK solvers' frame)."""
        return self.robot.pose.inv() * pose

    def solve_ik(self, target: Pose, q0: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Joint solution (N, 7) for world-frame tool targets, seeded at full qpos q0 (N, 9), and success (N,)."""
        return self._solve_ik_once(target, q0)

    def choose_grasp(self, target: Pose, q0: torch.Tensor) -> Pose:
        """Of a target and its symmetric twin (turned by pi about the tool axis: the Panda's fingers
        are symmetric, so both are the same grasp), the one whose IK solution lies nearer the current
        joints q0 (the largest joint change; the one solved where only one is). The tool rotations to
        the two often differ by a few degrees only, and the nearer one then may need the wrist turned
        the long way, the arm's elbow swung up and joints at their limits."""
        twin = flip_about_tool_axis(target)
        q_target, ok = self.solve_ik(target, q0)
        q_twin, ok_twin = self.solve_ik(twin, q0)
        now = q0[:, :ARM_DOF]
        closer = (q_twin - now).abs().amax(-1) < (q_target - now).abs().amax(-1)
        use_twin = ok_twin & (~ok | closer)
        return Pose.create_from_pq(target.p, torch.where(use_twin[:, None], twin.q, target.q))

    def _solve_ik_once(self, target: Pose, q0: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """One IK solve per env (Pinocchio on CPU, batched on GPU); solutions wrapped by 2 pi into the limits."""
        base = self.to_base(target)
        if self.kin.use_gpu_ik:
            return self._solve_ik_gpu(base, q0)
        q_out, ok = q0[:, :ARM_DOF].clone(), torch.zeros(len(q0), dtype=torch.bool, device=q0.device)
        mask = self.kin.qmask.cpu().numpy()
        for i in range(len(q0)):
            for seed in [q0[i].cpu().numpy(), *self.extra_seeds]:
                result, success, _ = self.kin.pmodel.compute_inverse_kinematics(
                    self.kin.end_link_idx, base[i].sp, initial_qpos=seed, active_qmask=mask,
                    max_iterations=self.cfg.ik_iterations)
                q = self._wrap_into_limits(torch.as_tensor(result[:ARM_DOF], dtype=q0.dtype, device=q0.device))
                if success and self._within_limits(q):
                    q_out[i], ok[i] = q, True
                    break
        return q_out, ok

    def _wrap_into_limits(self, q: torch.Tensor) -> torch.Tensor:
        """Shift revolute joint angles by multiples of 2 pi towards the middle of their limits."""
        mid = (self.q_low + self.q_high) / 2
        return q - 2 * math.pi * torch.round((q - mid) / (2 * math.pi))

    def _within_limits(self, q: torch.Tensor) -> bool:
        """Whether joint angles (7,) lie inside the joint limits (1e-4 rad slack)."""
        return bool(((q >= self.q_low - 1e-4) & (q <= self.q_high + 1e-4)).all())

    def _solve_ik_gpu(self, base: Pose, q0: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Batched damped-least-squares IK iterated to convergence (GPU simulation)."""
        q = q0.clone()
        for _ in range(self.cfg.ik_iterations):
            q[:, :ARM_DOF] = self.kin.compute_ik(base, q)
        q[:, :ARM_DOF] = self._wrap_into_limits(q[:, :ARM_DOF])
        fk = self.kin.pk_chain.forward_kinematics(q[:, :ARM_DOF]).get_matrix()
        reached = Pose.create_from_pq(fk[:, :3, 3], matrix_to_quaternion(fk[:, :3, :3]))
        inside = ((q[:, :ARM_DOF] >= self.q_low - 1e-4) & (q[:, :ARM_DOF] <= self.q_high + 1e-4)).all(-1)
        ok = ((reached.p - base.p).norm(dim=-1) < 1e-3) & (rotation_error(reached.q, base.q) < 1e-2) & inside
        return q[:, :ARM_DOF], ok

    # -- the path -----------------------------------------------------------------------------
    def plan(self, target: Pose) -> tuple[torch.Tensor, torch.Tensor]:
        """Joint path (N, T, 7) from the current configuration to the target, and IK success (N,).

        Of the target and its symmetric twin the one nearer the current joints is taken (`choose_grasp`).
        Sub-targets on the straight line are solved in order, each seeded by the last, so the
        path stays on one branch of the arm's kinematics; where one of them has no solution the
        target is solved directly and the path is a joint-space line.
        """
        q_now = self.robot.get_qpos()
        target = self.choose_grasp(target, q_now)
        tcp = self.env.agent.tcp.pose
        dist = (target.p - tcp.p).norm(dim=-1).max().item()
        ang = rotation_error(target.q, tcp.q).max().item()
        n = max(1, math.ceil(max(dist / self.cfg.cartesian_step, ang / self.cfg.cartesian_step_rot)))
        knots, seed = [q_now[:, :ARM_DOF]], q_now.clone()
        line_ok = torch.ones(len(q_now), dtype=torch.bool, device=q_now.device)
        for k in range(1, n + 1):
            t = torch.full((len(q_now),), k / n, device=q_now.device)
            sub = Pose.create_from_pq(tcp.p + (target.p - tcp.p) * t[:, None], slerp(tcp.q, target.q, t))
            q_sub, sub_ok = self.solve_ik(sub, seed)
            line_ok &= sub_ok
            seed[:, :ARM_DOF] = torch.where(sub_ok[:, None], q_sub, seed[:, :ARM_DOF])
            knots.append(seed[:, :ARM_DOF].clone())
        path, ok = torch.stack(knots, dim=1), line_ok.clone()
        if not line_ok.all():
            q_goal, direct_ok = self.solve_ik(target, q_now)
            direct = _resample(torch.stack([q_now[:, :ARM_DOF], q_goal], dim=1), path.shape[1])
            path = torch.where(line_ok[:, None, None], path, direct)
            ok |= direct_ok
        return _densify(path, self.cfg.max_joint_step), ok

    # -- execution ----------------------------------------------------------------------------
    def execute(self, target: Pose, gripper_open: torch.Tensor) -> torch.Tensor:
        """Move every env's tool to its target, then set its gripper; returns Status codes (N,).

        Targets below `min_height` are not planned (the arm and gripper stay, as for an IK failure).
        """
        env, cfg = self.env, self.cfg
        q_start = self.robot.get_qpos()[:, :ARM_DOF]
        inside = target.p[:, 2] >= cfg.min_height
        path, ok = self.plan(target)
        ok &= inside
        path = torch.where(ok[:, None, None], path, q_start[:, None])
        budget = cfg.max_control_steps - cfg.settle_steps - cfg.gripper_steps
        path = path[:, :budget]
        for t in range(path.shape[1]):
            env.drive(path[:, t])
        goal = path[:, -1]
        for _ in range(cfg.settle_steps):
            env.drive(goal)
            if self.robot.get_qvel()[:, :ARM_DOF].abs().max() < 1e-2 and self._reached(target).all():
                break
        reached = self._reached(target)
        new_grip = torch.where(ok, gripper_open.to(env.gripper_open), env.gripper_open)
        if (new_grip != env.gripper_open).any():
            env.gripper_open = new_grip
            for _ in range(cfg.gripper_steps):
                env.drive(goal)
        status = torch.full_like(ok, Status.REACHED, dtype=torch.int32)
        status[~reached] = Status.NOT_REACHED
        status[~ok] = Status.IK_FAILED
        status[~inside] = Status.OUT_OF_WORKSPACE
        return status

    def _reached(self, target: Pose) -> torch.Tensor:
        """Whether each env's tool is within the tolerance of its target (N,)."""
        tcp = self.env.agent.tcp.pose
        rot = torch.minimum(rotation_error(tcp.q, target.q), rotation_error(tcp.q, flip_about_tool_axis(target).q))
        return ((tcp.p - target.p).norm(dim=-1) < self.cfg.pos_tolerance) & (rot < self.cfg.rot_tolerance)


def _densify(path: torch.Tensor, max_step: float) -> torch.Tensor:
    """Insert joint-space points so no joint changes by more than max_step between points."""
    pieces = [path[:, :1]]
    for k in range(1, path.shape[1]):
        a, b = path[:, k - 1], path[:, k]
        m = max(1, math.ceil((b - a).abs().max().item() / max_step))
        t = torch.arange(1, m + 1, device=path.device, dtype=path.dtype) / m
        pieces.append(a[:, None] + (b - a)[:, None] * t[None, :, None])
    return torch.cat(pieces, dim=1)


def _resample(path: torch.Tensor, n: int) -> torch.Tensor:
    """Linear joint-space path of n points along a two-point path (N, 2, D)."""
    t = torch.linspace(0, 1, n, device=path.device, dtype=path.dtype)
    return path[:, :1] + (path[:, 1:] - path[:, :1]) * t[None, :, None]

