"""The flat views of an observation that exported demos and the submission adapter share.

A policy trained on an export sees, at every env step (an observe or an act phase), `STATE`: the arm's joints, the
tool pose, the gripper command, the moving camera's viewpoint and the phase, as one vector of `STATE_WIDTH`, and the
moving camera's RGB picture (`IMAGE`), and answers with one `ota_skill.sim.actions.FLAT_ACTION` row, of which the
phase it is in reads its part. Everything here is what a non-privileged submission sees too
(`ota_skill.submissions.contract.visible`), so a policy trained on it can be submitted
(`ota_skill.submissions.adapter`).
"""

from __future__ import annotations

import numpy as np
import torch

STATE: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("agent", "qpos", ("joint1", "joint2", "joint3", "joint4", "joint5", "joint6", "joint7", "finger_left",
                       "finger_right")),
    ("extra", "tcp_pose", ("tcp_x", "tcp_y", "tcp_z", "tcp_qw", "tcp_qx", "tcp_qy", "tcp_qz")),
    ("extra", "gripper_open", ("gripper_open",)),
    ("extra", "camera", ("theta", "phi")),
    ("extra", "phase", ("phase",)),
)
"""The state vector's parts: (observation group, key, the names of its columns), in order. Units: rad and m for the
joints, m and a wxyz quaternion (world frame) for the tool, 1 = open for the gripper command, rad for the
viewpoint (world frame), 0 = observe / 1 = act for the phase."""
STATE_NAMES: tuple[str, ...] = tuple(name for *_, names in STATE for name in names)
"""The state vector's column names."""
STATE_WIDTH = len(STATE_NAMES)
"""Columns of the state vector."""
CAMERA = "active"
"""The moving camera, whose picture an export keeps as its one image stream."""
IMAGE = ("sensor_data", CAMERA, "rgb")
"""Where that picture lies in an observation: (H, W, 3) uint8 per env."""


def state_vector(obs: dict):
    """The `STATE` columns of an observation (ManiSkill's dict layout, numpy or torch, any leading axes: (N, ...) for
    a live env, (T, ...) for a stored trajectory) as one (..., `STATE_WIDTH`) float32 array of the same kind."""
    parts = []
    lead = np.shape(obs["agent"]["qpos"])[:-1]
    for group, key, names in STATE:
        value = obs[group][key]
        if tuple(np.shape(value)) == tuple(lead):
            value = value[..., None]
        if np.shape(value)[-1] != len(names):
            raise ValueError(f"obs[{group!r}][{key!r}] has shape {tuple(np.shape(value))}; expected {len(names)} "
                             f"columns ({', '.join(names)}) after the leading axes {tuple(lead)}")
        parts.append(value)
    if torch.is_tensor(parts[0]):
        return torch.cat([torch.as_tensor(p, dtype=torch.float32, device=parts[0].device) for p in parts], -1)
    return np.concatenate([np.asarray(p, dtype=np.float32) for p in parts], -1)


def image(obs: dict):
    """The moving camera's RGB picture of an observation, (..., H, W, 3) uint8."""
    group, camera, key = IMAGE
    if camera not in obs.get(group, {}):
        raise ValueError(f"the observation has no {camera!r} camera picture; export with an rgb obs mode and the "
                         f"active camera set")
    return obs[group][camera][key]
