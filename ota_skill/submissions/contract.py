"""What a submission's policy sees and what it must return, checked on the evaluator's side.

**Observations.** A non-privileged policy gets, of each observation (ManiSkill's dict layout):
``agent`` (``qpos``, ``qvel``), ``extra`` (`PROPRIOCEPTION`: tool pose, gripper command, finger joints,
camera viewpoint, phase), ``sensor_param`` (each camera's intrinsics and extrinsics) and, per camera of
its set, ``sensor_data`` ``rgb`` and ``depth``; segmentation only where its manifest declares it
(``"observations": ["segmentation"]``, `OBSERVATION_EXTRAS`), and no simulator state at all. Keys not
listed here are withheld. A privileged policy gets the whole observation.

**Actions.** ``observe`` returns the viewpoint (1, 2) (theta, phi) rad inside the viewpoint grid's
bounds; ``act`` the gripper target (1, 8) ``[x, y, z, qw, qx, qy, qz, gripper_open]``: the position inside
the env's workspace (``SCENE_BOUNDS`` around the grid centre), a unit quaternion (norm within
`QUATERNION_TOLERANCE` of 1), gripper_open in [0, 1]. Both as a floating array or tensor, finite.
Nothing is reshaped or clipped: anything else is a `ContractError` that names the value and what was
expected.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

PROPRIOCEPTION = ("tcp_pose", "gripper_open", "finger_qpos", "camera", "phase")
"""The ``obs["extra"]`` keys a non-privileged policy sees (`ActiveCameraEnv._get_obs_extra`)."""
AGENT_KEYS = ("qpos", "qvel")
"""The ``obs["agent"]`` keys a non-privileged policy sees (the arm's joints)."""
IMAGE_KEYS = ("rgb", "depth")
"""The ``obs["sensor_data"][camera]`` keys a non-privileged policy always sees."""
OBSERVATION_EXTRAS = ("segmentation",)
"""What a non-privileged manifest may declare in ``observations`` to see as well."""
QUATERNION_TOLERANCE = 1e-3
"""How far a gripper target's quaternion norm may be from 1."""
POSE_LAYOUT = "[x, y, z, qw, qx, qy, qz, gripper_open]"
"""The gripper target's fields, in order."""


class ContractError(ValueError):
    """A policy output that breaks the contract; the message names the value and what was expected."""


def visible(obs: dict, extras: tuple[str, ...] = (), privileged: bool = False) -> dict:
    """The part of an observation a policy may see (the whole of it when privileged)."""
    if privileged:
        return obs
    images = IMAGE_KEYS + tuple(e for e in extras if e in OBSERVATION_EXTRAS)
    out = {"agent": {k: v for k, v in obs.get("agent", {}).items() if k in AGENT_KEYS},
           "extra": {k: v for k, v in obs.get("extra", {}).items() if k in PROPRIOCEPTION}}
    if "sensor_data" in obs:
        out["sensor_data"] = {cam: {k: v for k, v in data.items() if k in images}
                              for cam, data in obs["sensor_data"].items()}
        out["sensor_param"] = obs.get("sensor_param", {})
    return out


def _summary(a: np.ndarray) -> str:
    """A short text of an array's values."""
    return np.array2string(a, precision=4, threshold=16, separator=", ")


@dataclass(frozen=True)
class Contract:
    """The ranges a task's actions must lie in (one env, num_envs = 1)."""

    view_low: tuple[float, float]
    """Lowest (theta, phi) (rad)."""
    view_high: tuple[float, float]
    """Highest (theta, phi) (rad)."""
    workspace_low: tuple[float, float, float]
    """Lowest gripper target position (m, world)."""
    workspace_high: tuple[float, float, float]
    """Highest gripper target position (m, world)."""

    @classmethod
    def of_env(cls, env) -> Contract:
        """The contract of a built environment (its grid and workspace)."""
        base = env.unwrapped
        return cls.of(base.grid, base.SCENE_BOUNDS)

    @classmethod
    def of_task(cls, task: str) -> Contract:
        """The contract of a task's environment as the evaluator builds it (the default grid)."""
        from ota_skill import tasks
        from ota_skill.sim.viewpoints import GRIDS
        return cls.of(GRIDS["paper"], tasks.env_class(task).SCENE_BOUNDS)

    @classmethod
    def of(cls, grid, scene_bounds) -> Contract:
        """From a `ViewpointGrid` and a workspace box around its centre."""
        b = grid.bounds.tolist()
        c = grid.centre
        return cls(tuple(b[0]), tuple(b[1]), tuple(scene_bounds[i] + c[i] for i in range(3)),
                   tuple(scene_bounds[3 + i] + c[i] for i in range(3)))

    @staticmethod
    def _array(value, width: int, what: str) -> np.ndarray:
        """A finite floating (1, width) array, or a ContractError saying which of those it is not; `value` is
        the decoded array, or the name of the type returned instead of one (a str)."""
        if not isinstance(value, np.ndarray):
            kind = value if isinstance(value, str) else type(value).__name__
            raise ContractError(f"returned a {kind}; expected a float tensor of shape (1, {width}) {what}")
        if value.dtype.kind != "f":
            raise ContractError(f"returned dtype {value.dtype}; expected a float tensor (float32) of shape "
                                f"(1, {width}) {what}")
        if value.shape != (1, width):
            raise ContractError(f"returned shape {tuple(value.shape)}; expected (1, {width}) {what} "
                                f"(nothing is reshaped)")
        if not np.isfinite(value).all():
            raise ContractError(f"returned a NaN or inf: {_summary(value)}; expected finite values {what}")
        return value

    def check_view(self, value) -> torch.Tensor:
        """An observe() output as a (1, 2) float32 tensor, or a ContractError."""
        a = self._array(value, 2, "(theta, phi) rad")
        lo, hi = np.array(self.view_low), np.array(self.view_high)
        if ((a < lo) | (a > hi)).any():
            raise ContractError(f"returned viewpoint {_summary(a)}; expected theta in [{lo[0]:.4f}, {hi[0]:.4f}] "
                                f"and phi in [{lo[1]:.4f}, {hi[1]:.4f}] rad (nothing is clipped)")
        return torch.as_tensor(a, dtype=torch.float32)

    def check_pose(self, value) -> torch.Tensor:
        """An act() output as a (1, 8) float32 tensor, or a ContractError."""
        a = self._array(value, 8, POSE_LAYOUT)
        lo, hi = np.array(self.workspace_low), np.array(self.workspace_high)
        xyz, quat, grip = a[0, :3], a[0, 3:7], a[0, 7]
        if ((xyz < lo) | (xyz > hi)).any():
            raise ContractError(f"returned position {_summary(xyz)} m; expected it inside the workspace "
                                f"{_summary(lo)}..{_summary(hi)} m (nothing is clipped)")
        norm = float(np.linalg.norm(quat))
        if abs(norm - 1) > QUATERNION_TOLERANCE:
            raise ContractError(f"returned quaternion {_summary(quat)} of norm {norm:.4f}; expected a unit "
                                f"quaternion (norm within {QUATERNION_TOLERANCE} of 1, wxyz)")
        if not 0 <= grip <= 1:
            raise ContractError(f"returned gripper_open {grip:.4f}; expected a value in [0, 1]")
        return torch.as_tensor(a, dtype=torch.float32)
