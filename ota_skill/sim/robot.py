"""The suite's robot: ManiSkill's Panda wrist-camera variant, drawn with a light camera body.

ManiSkill's ``panda_v3.urdf`` draws the wrist RealSense with a 21 MB STL (about 420,000
triangles), more than the rest of the scene together: on Mesa's lavapipe it made every
render 2.5x slower (0.13 s instead of 0.05 s for one 128x128 view). ``PandaOTA`` loads the
same URDF with that one visual replaced by the camera's own collision box; links, joints,
collisions, inertias and the SRDF are unchanged. The variant is derived at run time from the
installed ManiSkill asset (mesh paths made absolute) and cached under ``OTA_CACHE_DIR``
(default ``~/.cache/ota_skill``), keyed by a hash of the source, so nothing is downloaded.
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

from mani_skill.agents.registration import register_agent
from mani_skill.agents.robots.panda.panda_wristcam import PandaWristCam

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
