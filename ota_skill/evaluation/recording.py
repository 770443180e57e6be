"""ManiSkill's `RecordEpisode` on the OTA envs: trajectories (HDF5 + JSON) and videos, the arm's motion included.

As it ships, `RecordEpisode` fails on these envs: it samples one action at reset and `.repeat`s
it, and stacks every step's action into one array, so it needs a Box action space, while the OTA
envs take a dict with one key per phase (``{"view": (N, 2)}`` to observe, ``{"pose": (N, 8)}`` to
act); it stops with ``'dict' object has no attribute 'repeat'``. Its video also keeps one frame per
env step, and an act step is hundreds of control steps, so the arm's motion is never seen (its
``render_substeps`` renders every physics substep instead: five frames per control step).

`record_with_maniskill(env, output_dir, ...)` makes it work without changing either: `PhaseActions` gives
the env a Box action space of `ACTION_WIDTH` = 10, ``[theta, phi, x, y, z, qw, qx, qy, qz, gripper_open]``,
of which the current phase reads its half; `RecordOTAEpisode` (ManiSkill's class, with two overrides)
also takes the dict actions, storing them as that row with the unused half NaN, and takes a video
frame every ``every`` control steps of an act phase through the env's ``on_control_step`` hook. A
trajectory it saved replays by stepping ``PhaseActions(env)`` with its action rows from the same reset
seed, or by its env states (``env.unwrapped.set_state_dict(common.batch(state))``: the OTA envs' state,
which includes phase, gripper command and step count, is set with its batch axis).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch
from mani_skill.utils.wrappers.record import RecordEpisode

from ota_skill.sim.active_env import Phase

ACTION_WIDTH = 10
"""Width of a `PhaseActions` action: the observe phase's 2 (theta, phi) then the act phase's 8."""
VIEW, POSE = slice(0, 2), slice(2, ACTION_WIDTH)
"""Where each phase's action lies in a `PhaseActions` action."""
CONTROL_STEPS_PER_FRAME = 5
"""Default control steps between two video frames of an act phase (0.25 s at the envs' 20 Hz control)."""


class PhaseActions(gym.ActionWrapper):
    """An OTA env with a Box action space of `ACTION_WIDTH`; each phase reads its half (dicts pass through)."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        spaces = env.unwrapped.single_action_space
        low = np.concatenate([spaces["view"].low, spaces["pose"].low]).astype(np.float32)
        high = np.concatenate([spaces["view"].high, spaces["pose"].high]).astype(np.float32)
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
            raise ValueError(f"a PhaseActions action has {ACTION_WIDTH} columns [theta, phi, x, y, z, qw, qx, qy, qz, "
                             f"gripper_open], got shape {tuple(a.shape)}")
        return {"view": a[:, VIEW]} if self.env.unwrapped.phase == Phase.OBSERVE else {"pose": a[:, POSE]}


def flatten(action, phase: Phase, num_envs: int) -> torch.Tensor:
    """A dict action of a phase as a (N, 10) `PhaseActions` row, the other phase's half NaN; rows pass through."""
    if not isinstance(action, dict):
        return torch.as_tensor(np.asarray(action) if not torch.is_tensor(action) else action, dtype=torch.float32)
    key, part = ("view", VIEW) if phase == Phase.OBSERVE else ("pose", POSE)
    if key not in action:
        raise ValueError(f"the env is in the {phase.name.lower()} phase and expects action[{key!r}]; "
                         f"got keys {sorted(action)}")
    value = torch.as_tensor(action[key], dtype=torch.float32).reshape(num_envs, -1).cpu()
    row = torch.full((num_envs, ACTION_WIDTH), torch.nan)
    row[:, part] = value
    return row


class RecordOTAEpisode(RecordEpisode):
    """ManiSkill's `RecordEpisode` that also takes dict actions and films act phases every `every` control steps."""

    def __init__(self, env: gym.Env, output_dir: str, every: int = CONTROL_STEPS_PER_FRAME, **kwargs):
        if not isinstance(env, PhaseActions):
            raise ValueError("RecordOTAEpisode records a PhaseActions env; use record_with_maniskill(env, ...)")
        if every < 1:
            raise ValueError(f"every must be >= 1 control step, got {every}")
        super().__init__(env, output_dir, **kwargs)
        self.every, self._control_steps = every, 0
        self._previous_hook = self.base_env.on_control_step
        self.base_env.on_control_step = self._film

    def _film(self) -> None:
        """After every control step: a video frame every `every` of them."""
        if self._previous_hook is not None:
            self._previous_hook()
        self._control_steps += 1
        if self._save_video and self._control_steps % self.every == 0:
            self.render_images.append(self.capture_image())

    def step(self, action):
        """ManiSkill's step with the action as a (N, 10) row (what the trajectory stores)."""
        return super().step(flatten(action, self.base_env.phase, self.num_envs))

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
