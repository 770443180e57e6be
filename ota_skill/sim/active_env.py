"""ActiveCameraEnv: the ManiSkill base environment every task of the suite derives from.

One step of the paper (Sec. III) is two environment phases:

* **observe** - the action is a camera target ``(theta, phi)`` on the hemisphere
  (:mod:`ota_skill.sim.viewpoints`); the active camera moves there and the new view comes
  back. The arm does not move, the reward is 0 and the episode cannot end.
* **act** - the action is a gripper target ``[x, y, z, qw, qx, qy, qz, gripper_open]`` in the
  world frame; :class:`~ota_skill.sim.executor.Executor` drives the arm there, then the task
  reward (1 on success), the execution status and the termination come back. As in the released
  stack, only an invalid action (no IK solution, a target below the table) is an execution failure
  (``info["fail"]``) and ends the episode; a motion blocked by contact is recorded
  (``execution_status`` ``NOT_REACHED``) and the episode goes on. ``strict_execution=True`` makes
  ``NOT_REACHED`` a failure too.

Fixed-camera methods use a camera set without ``active``: observe is skipped and every step
is an act step. An episode has at most ``MAX_STEPS`` act steps. Every tensor carries the
leading ``num_envs`` axis. The camera mount is a kinematic actor, so on the GPU backend a
moved viewpoint is pushed with ``_gpu_apply_all``/``_gpu_fetch_all`` as ManiSkill requires.

Reconfiguration (``_load_agent`` + ``_load_scene``) builds the table, the robot, the camera
mount and the task's objects once; ``_initialize_episode`` re-poses them each episode.

What a task writes (the task-authoring kit): ``_load_scene``, which builds its objects (builders of
:mod:`ota_skill.sim.build`) and declares the privileged state it exposes with
:meth:`~ActiveCameraEnv.observe_state`; ``_initialize_episode``, which draws a pose on the table with
:meth:`~ActiveCameraEnv._sample_table_pose` and puts its bodies there at rest with
:meth:`~ActiveCameraEnv._place` (frames and regions from :mod:`ota_skill.sim.poses`); ``evaluate``;
and ``demo_keyframes``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum

import gymnasium as gym
import numpy as np
import sapien
import torch
from mani_skill.envs.sapien_env import BaseEnv
from mani_skill.sensors.camera import CameraConfig
from mani_skill.utils import sapien_utils
from mani_skill.utils.scene_builder.table import TableSceneBuilder
from mani_skill.utils.structs import Actor, Articulation, ArticulationJoint
from mani_skill.utils.structs.pose import Pose

from ota_skill import protocol

from . import actions, cameras, robot
from .executor import Executor, ExecutorConfig, Status, is_invalid
from .poses import yaw_quat
from .robot import PandaOTA
from .viewpoints import GRIDS, ViewpointGrid


class Phase(IntEnum):
    """Which half of the paper's step the environment expects next."""

    OBSERVE = 0
    ACT = 1


@dataclass
class Keyframe:
    """One demo waypoint, batched: tool target (N, 7), gripper state (N,), demo viewpoint (N, 2)."""

    name: str
    pose: torch.Tensor
    gripper_open: torch.Tensor
    view: torch.Tensor


class ActiveCameraEnv(BaseEnv):
    """A table-top Panda scene with an active camera on a hemisphere and RLBench's fixed cameras."""

    SUPPORTED_ROBOTS = ["panda_ota"]
    SUPPORTED_REWARD_MODES = ("sparse", "none")
    agent: PandaOTA

    MAX_STEPS = protocol.MAX_STEPS
    """Act steps per episode (paper: 10; its one home is `ota_skill.protocol.MAX_STEPS`)."""
    ROBOT_BASE = (-0.615, 0.0, 0.0)
    """ManiSkill's table-top Panda base position (m, world; the table top is z = 0), where ``REST_QPOS`` is
    written for; a task's robot stands ``ROBOT_ADVANCE`` ahead of it (`robot_base`)."""
    ROBOT_ADVANCE = 0.0
    """How far the task's robot base stands ahead of ``ROBOT_BASE``, along +x towards the table centre (m): per
    task, the smallest whole centimetre that brings every demo keyframe of seeds 0-49 within 0.68 m of the
    shoulder; the scene stays where it is (docs/tasks.md, "Where the robot stands")."""
    SCENE_BOUNDS = (-0.5, -0.5, -0.15, 0.5, 0.5, 0.85)
    """The 1 m^3 workspace around the viewpoint centre (m): NBV's scene grid, and where act targets may lie.
    Fixed to the table as RLBench's is: for the tasks' advances it runs from about 0 to 1 m ahead of the
    shoulder, as RLBench's and ARM's do (docs/tasks.md, "Where the robot stands")."""
    INTERACTION_THRESHOLD = 0.01
    """An act step interacts when a task body moves or a task joint turns by more than this (m or rad)."""
    REST_QPOS = (0.0, 0.1, 0.0, -1.6, 0.0, 1.7, math.pi / 4, 0.04, 0.04)
    """Panda joints at reset from ``ROBOT_BASE`` (rad, m): the open gripper 0.46 m above the table at x = -0.02,
    pointing down, the wrist camera overlooking the workspace; a task's robot rests in `rest_qpos`."""
    REST_TURN = 0.0
    """Joint 1 of the rest pose, added to ``REST_QPOS``'s (rad), the hand held in place: + swings the elbow to the
    robot's left, - to its right, away from a tall object beside the robot (docs/tasks.md)."""
    ROBOT_INIT_QPOS_NOISE = 0.02
    """Std of the Gaussian noise added to the arm joints of the rest pose at reset (rad)."""

    def __init__(self, *args, camera_set: str = "active", viewpoint_grid: str | ViewpointGrid = "paper",
                 executor: ExecutorConfig = ExecutorConfig(), strict_execution: bool = False,
                 robot_uids: str = "panda_ota", obs_mode: str = "rgb+depth+segmentation",
                 control_mode: str = "pd_joint_pos", **kwargs):
        self.camera_names = cameras.parse_camera_set(camera_set)
        self.strict_execution = strict_execution
        self.camera_set = camera_set
        if isinstance(viewpoint_grid, str):
            if viewpoint_grid not in GRIDS:
                raise ValueError(f"unknown viewpoint grid {viewpoint_grid!r}: use one of {sorted(GRIDS)}")
            viewpoint_grid = GRIDS[viewpoint_grid]
        self.grid = viewpoint_grid
        self.observe_enabled = "active" in self.camera_names
        self._executor_config = executor
        self._executor: Executor | None = None
        self.on_control_step: Callable[[], None] | None = None
        """Called after every control step of an act phase (None: nothing)."""
        self.phase = Phase.OBSERVE if self.observe_enabled else Phase.ACT
        if control_mode != "pd_joint_pos":
            raise ValueError(f"the executor drives pd_joint_pos; control_mode={control_mode!r} is not supported")
        super().__init__(*args, robot_uids=robot_uids, obs_mode=obs_mode, control_mode=control_mode, **kwargs)
        self._set_action_spaces()

    # -- configuration ----------------------------------------------------------------------
    @property
    def _default_sensor_configs(self):
        size, fov, near, far = cameras.IMAGE_SIZE, cameras.FOV, cameras.NEAR, cameras.FAR
        configs = []
        for name in self.camera_names:
            if name == "active":
                configs.append(CameraConfig("active", sapien.Pose(), size, size, fov, near, far,
                                            mount=self.camera_mount))
            elif name == "wrist":
                configs.append(CameraConfig("wrist", sapien.Pose(), size, size, fov, near, far,
                                            mount=self.agent.robot.links_map[cameras.WRIST_MOUNT_LINK]))
            else:
                eye = cameras.FRONT_EYE if name == "front" else cameras.OVERHEAD_EYE
                configs.append(CameraConfig(name, sapien_utils.look_at(eye, cameras.FIXED_TARGET),
                                            size, size, fov, near, far))
        return configs

    @property
    def _default_human_render_camera_configs(self):
        pose = sapien_utils.look_at([0.9, -0.9, 0.9], [0.0, 0.0, 0.15])
        return CameraConfig("render_camera", pose, 512, 512, 1.0, 0.01, 100)

    @property
    def robot_base(self) -> tuple[float, float, float]:
        """Where the task's Panda base stands (m, world): ``ROBOT_BASE`` moved ``ROBOT_ADVANCE`` along +x."""
        x, y, z = self.ROBOT_BASE
        return (x + self.ROBOT_ADVANCE, y, z)

    @property
    def rest_qpos(self) -> tuple[float, ...]:
        """Panda joints at reset from `robot_base`: the hand where ``REST_QPOS`` holds it from ``ROBOT_BASE``,
        joint 1 turned by ``REST_TURN`` (`ota_skill.sim.robot.rest_qpos`)."""
        return robot.rest_qpos(self.REST_QPOS, self.ROBOT_ADVANCE, self.REST_TURN)

    # -- reconfiguration: what every task shares --------------------------------------------
    def _load_agent(self, options: dict):
        super()._load_agent(options, sapien.Pose(p=list(self.robot_base)))
        self._executor = None  # it holds the robot of the scene built before (reconfiguration_freq > 0)
        self.table_scene = TableSceneBuilder(self, robot_init_qpos_noise=self.ROBOT_INIT_QPOS_NOISE)
        self.table_scene.build()
        mount = self.scene.create_actor_builder()
        mount.initial_pose = sapien.Pose(p=[0, 0, 1])
        self.camera_mount = mount.build_kinematic(name="camera_mount")
        self._state_parts: dict[str, Actor | Articulation | ArticulationJoint | list[Actor]] = {}

    def observe_state(self, **parts: Actor | Articulation | ArticulationJoint | list[Actor]) -> None:
        """Declare (in ``_load_scene``) the task's privileged state, observed in state obs modes only, as
        obs key = part: an actor or articulation gives its pose (N, 7), a joint its qpos, a list of actors
        their poses side by side. ``_get_obs_extra`` adds them in the order declared."""
        self._state_parts.update(parts)

    # -- episode initialisation -------------------------------------------------------------
    def reset(self, seed=None, options=None):
        """ManiSkill's reset; an int seed also seeds gymnasium's ``np_random`` (its env checker asks)."""
        if isinstance(seed, int):
            gym.Env.reset(self, seed=seed)
        return super().reset(seed=seed, options=options)

    def _initialize_episode(self, env_idx: torch.Tensor, options: dict):
        """Reset the table, the robot (rest pose + noise), the camera and the phase; tasks extend it."""
        with torch.device(self.device):
            b = len(env_idx)
            self.table_scene.table.set_pose(sapien.Pose(p=[-0.12, 0, -0.9196429], q=[0.7071068, 0, 0, 0.7071068]))
            rest = torch.tensor(self.rest_qpos)
            noise = self._batched_episode_rng[env_idx].normal(0, self.ROBOT_INIT_QPOS_NOISE, len(rest))
            qpos = rest + torch.as_tensor(noise, dtype=torch.float32)
            qpos[:, -2:] = rest[-2:]
            self.agent.reset(qpos)
            self.agent.robot.set_pose(sapien.Pose(p=list(self.robot_base)))
            if not hasattr(self, "viewpoint"):
                self.viewpoint = self.grid.initial(self.num_envs).to(self.device)
                self.gripper_open = torch.ones(self.num_envs, dtype=torch.bool)
                self.last_status = torch.full((self.num_envs,), Status.REACHED, dtype=torch.int32)
                self.interacted = torch.zeros(self.num_envs, dtype=torch.bool)
            self.viewpoint[env_idx] = self.grid.initial(b).to(self.device)
            self.camera_mount.set_pose(self._camera_pose(self.viewpoint[env_idx]))
            self.gripper_open[env_idx] = True
            self.last_status[env_idx] = Status.REACHED
            self.interacted[env_idx] = False
            self.phase = Phase.OBSERVE if self.observe_enabled else Phase.ACT

    def _sample(self, env_idx: torch.Tensor, low, high) -> torch.Tensor:
        """Seeded per-env uniform samples in [low, high] (array-likes of one shape) -> (b, *shape)."""
        low, high = np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64)
        draw = self._batched_episode_rng[env_idx].uniform(0.0, 1.0, low.shape if low.shape else 1)
        x = low + (high - low) * np.asarray(draw).reshape(len(env_idx), *low.shape)
        return torch.as_tensor(x, dtype=torch.float32, device=self.device)

    def _sample_table_pose(self, env_idx: torch.Tensor, spawn_xy, yaw_range,
                           yaw_offset: float = 0.0) -> tuple[Pose, torch.Tensor]:
        """A seeded pose on the table top (z = 0) for each env being reset: (x, y) uniform in spawn_xy
        ``(low, high)``, then the yaw about z uniform in yaw_range (rad) plus yaw_offset. Returns the
        pose (b,) and the yaw (b,)."""
        xy = self._sample(env_idx, *spawn_xy)
        yaw = self._sample(env_idx, *yaw_range)
        if yaw_offset:
            yaw = yaw_offset + yaw
        p = torch.cat([xy, torch.zeros(len(env_idx), 1, device=self.device)], dim=-1)
        return Pose.create_from_pq(p, yaw_quat(yaw)), yaw

    def _place(self, body: Actor | Articulation, pose: Pose, qpos: torch.Tensor | None = None) -> None:
        """Put a body of the envs being reset (b rows, as ``_initialize_episode``'s env_idx) at pose, at rest:
        an articulation with its joints at qpos (b, dof) and zero joint velocities, a dynamic actor
        with zero velocities (a kinematic one only moves)."""
        body.set_pose(pose)
        if qpos is not None:
            body.set_qpos(qpos)
            body.set_qvel(torch.zeros_like(qpos))
        elif isinstance(body, Actor) and body.px_body_type == "dynamic":
            body.set_linear_velocity(torch.zeros(len(pose), 3, device=self.device))
            body.set_angular_velocity(torch.zeros(len(pose), 3, device=self.device))

    # -- the two phases ----------------------------------------------------------------------
    def _camera_pose(self, angles: torch.Tensor) -> Pose:
        """Look-at pose of the active camera for (N, 2) viewpoint angles."""
        eye = self.grid.position(angles)
        return sapien_utils.look_at(eye, torch.tensor(self.grid.centre).to(eye).expand_as(eye))

    def set_viewpoint(self, angles: torch.Tensor) -> None:
        """Move the active camera of every env to (N, 2) angles (validated; no rendering)."""
        angles = torch.as_tensor(angles, dtype=torch.float32, device=self.device)
        self.grid.validate(angles)
        if len(angles) != self.num_envs:
            raise ValueError(f"viewpoint has {len(angles)} rows, the env has num_envs={self.num_envs}")
        self.viewpoint = angles.clone()
        self.camera_mount.set_pose(self._camera_pose(angles))
        if self.gpu_sim_enabled:
            self.scene._gpu_apply_all()
            self.scene._gpu_fetch_all()

    def drive(self, q_arm: torch.Tensor) -> None:
        """One control step towards arm joint targets (N, 7), the gripper held at its command; then
        `on_control_step`, when set (the demo recorder keeps frames of the arm's motion through it)."""
        grip = torch.where(self.gripper_open, 1.0, -1.0).to(q_arm)[:, None]
        self._step_action(torch.cat([q_arm, grip], dim=-1))
        if self.on_control_step is not None:
            self.on_control_step()

    @property
    def executor(self) -> Executor:
        """The arm executor (built on first use, after the robot exists)."""
        if self._executor is None:
            self._executor = Executor(self, self._executor_config)
        return self._executor

    def step(self, action):
        """One phase: a viewpoint in observe, a gripper target in act (see the module docstring)."""
        a = self._parse_action(action)
        zeros = torch.zeros(self.num_envs, dtype=torch.bool, device=self.device)
        if self.phase == Phase.OBSERVE:
            self.set_viewpoint(a)
            self.phase = Phase.ACT
            info = self.get_info()
            obs = self.get_obs(info)
            return obs, torch.zeros(self.num_envs, device=self.device), zeros, zeros, info
        before = self._interaction_state()
        pose = Pose.create_from_pq(a[:, :3], a[:, 3:7])
        self.last_status = self.executor.execute(pose, a[:, 7] > 0.5)
        self.interacted = (self._interaction_state() - before).abs().amax(dim=-1) > self.INTERACTION_THRESHOLD
        self._elapsed_steps += 1
        self.phase = Phase.OBSERVE if self.observe_enabled else Phase.ACT
        info = self.get_info()
        obs = self.get_obs(info, unflattened=True)
        reward = self.get_reward(obs=obs, action=a, info=info)
        obs = self._flatten_raw_obs(obs)
        terminated = info["success"] | info["fail"]
        return obs, reward, terminated, zeros, info

    def _parse_action(self, action) -> torch.Tensor:
        """The current phase's action as a validated (N, D) tensor; ValueError on anything else (`actions`)."""
        return actions.parse_action(action, self.phase == Phase.OBSERVE, self.num_envs, self.device, self.grid,
                                    self.SCENE_BOUNDS)

    def _set_action_spaces(self) -> None:
        """Dict action space: 'view' (theta, phi) in radians, 'pose' [xyz, wxyz, gripper_open] (`actions`)."""
        self.single_action_space, self.action_space = actions.action_spaces(self.grid, self.SCENE_BOUNDS,
                                                                            self.num_envs)

    # -- info, reward, observation --------------------------------------------------------------
    def get_info(self) -> dict:
        """The task's evaluation plus phase, execution status, failure and whether the last act step interacted.

        ``fail``: the last act step was an invalid action (with ``strict_execution``: any status but reached).
        """
        info = super().get_info()
        info["execution_status"] = self.last_status.clone()
        info["fail"] = (self.last_status != Status.REACHED) if self.strict_execution else is_invalid(self.last_status)
        info["interacted"] = self.interacted.clone()
        info["phase"] = torch.full((self.num_envs,), int(self.phase), device=self.device)
        return info

    def compute_sparse_reward(self, obs, action, info) -> torch.Tensor:
        """The task reward r_task: 1 on success, else 0 (the paper's r_task in [0, 1])."""
        return info["success"].float()

    def _get_obs_with_sensor_data(self, info: dict, apply_texture_transforms: bool = True) -> dict:
        """ManiSkill's sensor observation with camera parameters copied (its intrinsics are a cached tensor)."""
        obs = super()._get_obs_with_sensor_data(info, apply_texture_transforms)
        obs["sensor_param"] = {cam: {k: v.clone() for k, v in par.items()} for cam, par in obs["sensor_param"].items()}
        return obs

    def _get_obs_extra(self, info: dict) -> dict:
        """Proprioception every method sees (tool pose, gripper state, camera viewpoint, phase), then in
        state obs modes the task's state declared with :meth:`observe_state`."""
        obs = dict(
            tcp_pose=self.agent.tcp.pose.raw_pose,
            gripper_open=self.gripper_open.float(),
            finger_qpos=self.agent.robot.get_qpos()[:, -2:],
            camera=self.viewpoint.clone(),
            phase=info["phase"].float(),
        )
        if "state" in self.obs_mode:
            obs.update((key, self._state_of(part)) for key, part in self._state_parts.items())
        return obs

    @staticmethod
    def _state_of(part) -> torch.Tensor:
        """The observed value of a part declared with :meth:`observe_state`."""
        if isinstance(part, (list, tuple)):
            return torch.cat([ActiveCameraEnv._state_of(p) for p in part], -1)
        if isinstance(part, ArticulationJoint):
            return part.qpos
        return part.pose.raw_pose

    def _interaction_state(self) -> torch.Tensor:
        """Positions of the task's dynamic bodies and joint positions of its articulations, (N, D)."""
        parts = [a.pose.p for name, a in self.scene.actors.items()
                 if name not in ("camera_mount", "table-workspace", "ground") and not a.px_body_type == "static"
                 and not a.px_body_type == "kinematic"]
        parts += [art.get_qpos() for name, art in self.scene.articulations.items() if art is not self.agent.robot]
        if not parts:
            return torch.zeros(self.num_envs, 1, device=self.device)
        return torch.cat(parts, dim=-1)

    # -- state save / restore ---------------------------------------------------------------
    def get_state_dict(self):
        """ManiSkill's sim state plus the phase, gripper command and act-step count."""
        state = super().get_state_dict()
        state["ota"] = dict(phase=torch.full((self.num_envs, 1), float(self.phase), device=self.device),
                            gripper_open=self.gripper_open.float()[:, None],
                            elapsed_steps=self._elapsed_steps.float()[:, None])
        return state

    def set_state_dict(self, state: dict, env_idx: torch.Tensor = None):
        """Restore a state from :meth:`get_state_dict`, with or without the batch axis (as ManiSkill's scene takes
        it: ``replay_trajectory --use-env-states`` passes one without); the viewpoint follows the restored mount."""
        state = dict(state)
        extra = state.pop("ota", None)
        super().set_state_dict(state, env_idx)
        self.viewpoint = self.grid.spherical(self.camera_mount.pose.p).to(self.device)
        if extra is not None:
            extra = {k: torch.as_tensor(v).reshape(-1, 1) for k, v in extra.items()}
            self.phase = Phase(int(extra["phase"][0, 0]))
            self.gripper_open = torch.as_tensor(extra["gripper_open"][:, 0] > 0.5, device=self.device)
            self._elapsed_steps = torch.as_tensor(extra["elapsed_steps"][:, 0], device=self.device).to(torch.int32)

    # -- demo helpers (tasks implement demo_keyframes) ------------------------------------------
    def demo_keyframes(self) -> list[Keyframe]:
        """The scripted demo's waypoints for the current episode, in order."""
        raise NotImplementedError

    def view_towards(self, point: torch.Tensor, direction: torch.Tensor) -> torch.Tensor:
        """Viewpoint where the ray from point (N, 3) along direction (N, 3) meets the sphere, clipped to the grid."""
        c = torch.tensor(self.grid.centre, device=point.device)
        d = direction / direction.norm(dim=-1, keepdim=True)
        o = point - c
        bq = (o * d).sum(-1)
        t = -bq + torch.sqrt(bq ** 2 - (o * o).sum(-1) + self.grid.radius ** 2)
        return self.grid.clip(self.grid.spherical(point + t[:, None] * d))
