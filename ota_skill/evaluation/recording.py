"""ManiSkill's `RecordEpisode` on the OTA envs: trajectories (HDF5 + JSON) and videos, the arm's motion included.

As it ships, `RecordEpisode` fails on these envs: it samples one action at reset and `.repeat`s
it, and stacks every step's action into one array, so it needs a Box action space, while the OTA
envs take a dict with one key per phase (``{"view": (N, 2)}`` to observe, ``{"pose": (N, 8)}`` to
act); it stops with ``'dict' object has no attribute 'repeat'``. Its video also keeps one frame per
env step, and an act step is hundreds of control steps, so the arm's motion is never seen (its
``render_substeps`` renders every physics substep instead: five frames per control step).

`record_with_maniskill(env, output_dir, ...)` makes it work without changing either: `PhaseActions` gives
the env a Box action space of `ACTION_WIDTH` = 10, the Dict space flattened as gymnasium does it
(`ota_skill.sim.actions.FLAT_ACTION`: ``[x, y, z, qw, qx, qy, qz, gripper_open, theta, phi]``, pose then view),
of which the current phase reads its part; `RecordOTAEpisode` (ManiSkill's class, with a few overrides)
also takes the dict actions, storing them as such rows whose other part holds that phase's values (the
camera where it is; the last gripper target, before the first the tool's pose and gripper at reset), so no
row has a NaN, and takes a video frame every ``every`` control steps of an act phase through the env's
``on_control_step`` hook. Its json names the env as ``ota_skill:OTA-<Name>-v1`` (`registration.qualified_id`).

So ManiSkill's own tools read what it saves: ``python -m mani_skill.trajectory.replay_trajectory`` makes the env
from the json (importing ``ota_skill`` through the id), wraps the Dict action space in its
``FlattenActionSpaceWrapper``, which reads the rows in that order, and replays by actions or by env states
(`ActiveCameraEnv.set_state_dict` takes them without the batch axis, as it passes them).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch
from mani_skill.utils.wrappers.record import RecordEpisode

from ota_skill.registration import qualified_id
from ota_skill.sim.actions import FLAT_ACTION, FLAT_POSE, FLAT_VIEW
from ota_skill.sim.active_env import Phase

ACTION_WIDTH = len(FLAT_ACTION)
"""Width of a `PhaseActions` action (`ota_skill.sim.actions.FLAT_ACTION`): the act phase's 8, then the observe
phase's 2."""
VIEW, POSE = FLAT_VIEW, FLAT_POSE
"""Where each phase's action lies in a `PhaseActions` action."""
CONTROL_STEPS_PER_FRAME = 5
"""Default control steps between two video frames of an act phase (0.25 s at the envs' 20 Hz control)."""


class PhaseActions(gym.ActionWrapper):
    """An OTA env with a Box action space of `ACTION_WIDTH` (its Dict space flattened, the order ManiSkill's
    ``FlattenActionSpaceWrapper`` reads); each phase reads its part (dicts pass through)."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        single = gym.spaces.utils.flatten_space(env.unwrapped.single_action_space)
        low, high = single.low.astype(np.float32), single.high.astype(np.float32)
        n = env.unwrapped.num_envs
        self.single_action_space = gym.spaces.Box(low, high, dtype=np.float32)
        self.action_space = gym.spaces.Box(np.tile(low, (n, 1)), np.tile(high, (n, 1)), dtype=np.float32)

    def action(self, action):
        """The current phase's dict action from a (N, 10) or (10,) row; a dict is passed on unchanged."""
        if isinstance(action, dict):
            return action
        a = torch.as_tensor(np.asarray(action) if not torch.is_tensor(action) else action, dtype=torch.float32)
        a = a[None] if a.ndim == 1 else a
        if a.shape[-1] != ACTION_WIDTH:
            raise ValueError(f"a PhaseActions action has {ACTION_WIDTH} columns {list(FLAT_ACTION)}, got shape "
                             f"{tuple(a.shape)}")
        return {"view": a[:, VIEW]} if self.env.unwrapped.phase == Phase.OBSERVE else {"pose": a[:, POSE]}


def held_row(env) -> torch.Tensor:
    """A (N, 10) row that holds an env where it is: the camera at its viewpoint, the tool's pose and gripper."""
    base = env.unwrapped
    row = torch.empty((base.num_envs, ACTION_WIDTH))
    row[:, POSE] = torch.cat([base.agent.tcp.pose.raw_pose, base.gripper_open.float()[:, None]], -1).cpu()
    row[:, VIEW] = base.viewpoint.cpu()
    return row


def flatten(action, phase: Phase, held: torch.Tensor) -> torch.Tensor:
    """A phase's action as a (N, 10) `PhaseActions` row, its other part taken from `held` (N, 10); a row (N, 10)
    or (10,) is taken as it is."""
    if not isinstance(action, dict):
        row = torch.as_tensor(np.asarray(action) if not torch.is_tensor(action) else action, dtype=torch.float32)
        return row.reshape(len(held), -1).cpu()
    key, part = ("view", VIEW) if phase == Phase.OBSERVE else ("pose", POSE)
    if key not in action:
        raise ValueError(f"the env is in the {phase.name.lower()} phase and expects action[{key!r}]; "
                         f"got keys {sorted(action)}")
    row = held.clone()
    row[:, part] = torch.as_tensor(action[key], dtype=torch.float32).reshape(len(held), -1).cpu()
    return row


class RecordOTAEpisode(RecordEpisode):
    """ManiSkill's `RecordEpisode` that also takes dict actions and films act phases every `every` control steps."""

    def __init__(self, env: gym.Env, output_dir: str, every: int = CONTROL_STEPS_PER_FRAME, **kwargs):
        if not isinstance(env, PhaseActions):
            raise ValueError("RecordOTAEpisode records a PhaseActions env; use record_with_maniskill(env, ...)")
        if every < 1:
            raise ValueError(f"every must be >= 1 control step, got {every}")
        super().__init__(env, output_dir, **kwargs)
        if getattr(self, "_json_data", {}).get("env_info"):
            self._json_data["env_info"]["env_id"] = qualified_id(self._json_data["env_info"]["env_id"])
        self.every, self._control_steps = every, 0
        self._held: torch.Tensor | None = None
        self._previous_hook = self.base_env.on_control_step
        self.base_env.on_control_step = self._film

    def _film(self) -> None:
        """After every control step: a video frame every `every` of them."""
        if self._previous_hook is not None:
            self._previous_hook()
        self._control_steps += 1
        if self._save_video and self._control_steps % self.every == 0:
            self.render_images.append(self.capture_image())

    def reset(self, *args, **kwargs):
        """ManiSkill's reset; the held row starts where the env is (`held_row`)."""
        out = super().reset(*args, **kwargs)
        self._held = held_row(self.env)
        return out

    def step(self, action):
        """ManiSkill's step with the action as a (N, 10) row (what the trajectory stores), the other phase held."""
        if self._held is None:
            self._held = held_row(self.env)
        row = flatten(action, self.base_env.phase, self._held)
        self._held = row.clone()
        return super().step(row)

    def close(self) -> None:
        """ManiSkill's close (which writes the files and closes the env), the control-step hook given back first."""
        if self.base_env.on_control_step == self._film:
            self.base_env.on_control_step = self._previous_hook
        super().close()


def record_with_maniskill(env: gym.Env, output_dir: str, every: int = CONTROL_STEPS_PER_FRAME,
                          **kwargs) -> RecordOTAEpisode:
    """An OTA env wrapped for ManiSkill's `RecordEpisode` (its keyword arguments: `save_trajectory`, `save_video`,
    `trajectory_name`, `video_fps`, ...); make the env with a `render_mode` (e.g. "rgb_array") to save videos."""
    return RecordOTAEpisode(PhaseActions(env), output_dir, every=every, **kwargs)
