"""The suite's robot: ManiSkill's Panda wrist-camera variant, drawn with a light camera body.

ManiSkill's ``panda_v3.urdf`` draws the wrist RealSense with a 21 MB STL (about 420,000
triangles), more than the rest of the scene together: on Mesa's lavapipe it made every
render 2.5x slower (0.13 s instead of 0.05 s for one 128x128 view). ``PandaOTA`` loads the
same URDF with that one visual replaced by the camera's own collision box; links, joints,
collisions, inertias and the SRDF are unchanged. The variant is derived at run time from the
installed ManiSkill asset (mesh paths made absolute) and cached under ``OTA_CACHE_DIR``
(default ``~/.cache/ota_skill``), keyed by a hash of the source, so nothing is downloaded.

`rest_qpos` solves the rest pose of a base that stands nearer the table than the one a rest pose was written
for, so that the resting hand stays where it was (each task places its robot, see ``ActiveCameraEnv``).
"""

from __future__ import annotations

import functools
import hashlib
import os
import re
from pathlib import Path

import numpy as np
import sapien
from mani_skill.agents.registration import register_agent
from mani_skill.agents.robots.panda.panda_wristcam import PandaWristCam
from sapien.wrapper.pinocchio_model import PinocchioModel

from ota_skill.utils.files import atomic_write_text

CACHE_DIR = Path(os.environ.get("OTA_CACHE_DIR", Path.home() / ".cache" / "ota_skill"))
"""Where derived robot descriptions are written (env var OTA_CACHE_DIR)."""
CAMERA_MESH = "realsense2_description/meshes/d415.stl"
"""The heavy wrist-camera visual that the light variant replaces."""
_CAMERA_LINK = re.compile(r'(<link name="camera_link">\s*)<visual>.*?</visual>(\s*<collision>(.*?)</collision>)', re.S)
"""The camera link: its visual (group 0 minus the rest), its collision (group 2) and that collision's body (group 3)."""


def light_urdf(source: str | Path = PandaWristCam.urdf_path) -> Path:
    """Path of `source` with the wrist camera drawn as its collision box (written once, then reused)."""
    source = Path(source)
    text = source.read_text()
    match = _CAMERA_LINK.search(text)
    if match is None or CAMERA_MESH not in match.group(0):
        raise RuntimeError(f"{source} no longer draws camera_link with {CAMERA_MESH}; update ota_skill.sim.robot")
    visual = f'<visual>{match.group(3)}<material name="aluminum"/></visual>'
    text = text[:match.start()] + match.group(1) + visual + match.group(2) + text[match.end():]
    text = re.sub(r'filename="(?!/)([^"]+)"', lambda m: f'filename="{source.parent / m.group(1)}"', text)
    target = CACHE_DIR / f"panda_ota_{hashlib.sha256(text.encode()).hexdigest()[:12]}.urdf"
    if not target.exists():
        atomic_write_text(target.with_suffix(".srdf"), source.with_suffix(".srdf").read_text())
        atomic_write_text(target, text)
    return target


JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8)) + ("panda_finger_joint1", "panda_finger_joint2")
"""The Panda's active joints in the order of its qpos (arm, then fingers)."""
TOOL_LINK = "panda_hand_tcp"
"""The link whose pose a rest pose fixes (the tool point between the fingertips, ManiSkill's TCP)."""


@functools.cache
def rest_qpos(reference: tuple[float, ...], advance: float, turn: float = 0.0) -> tuple[float, ...]:
    """The joints that hold the tool at the world pose where `reference` holds it, for a base standing
    `advance` (m) further along its +x axis, with joint 1 at `reference`'s plus `turn` (rad): joints 2-7
    re-solved by inverse kinematics seeded at `reference`, the fingers kept. A turn swings the elbow about the
    shoulder-hand line (positive: to the robot's left, +y). RuntimeError where no such pose exists."""
    model = PinocchioModel(light_urdf().read_text(), [0, 0, -9.81])
    model.set_joint_order(list(JOINTS))
    model.set_link_order([TOOL_LINK])
    q0 = np.asarray(reference, dtype=np.float64)
    model.compute_forward_kinematics(q0)
    tool = model.get_link_pose(0)
    target = sapien.Pose(tool.p - np.array([advance, 0.0, 0.0]), tool.q)
    seed = q0.copy()
    seed[0] += turn
    mask = np.zeros(len(JOINTS), dtype=np.int32)
    mask[1:7] = 1
    q, ok, _ = model.compute_inverse_kinematics(0, target, initial_qpos=seed, active_qmask=mask, eps=1e-6,
                                                max_iterations=1000)
    if not ok:
        raise RuntimeError(f"no rest pose holds the hand in place from a base {advance} m ahead with joint 1 "
                           f"turned by {turn} rad: the reference tool pose {tool} is out of reach")
    return tuple(float(v) for v in q)


@register_agent()
class PandaOTA(PandaWristCam):
    """The Panda wrist-camera variant with a box for a camera body; the env configures its camera."""

    uid = "panda_ota"

    @property
    def urdf_path(self) -> str:
        """The light variant of ``panda_v3.urdf`` (see the module docstring)."""
        return str(light_urdf())

    @property
    def _sensor_configs(self):
        return []
