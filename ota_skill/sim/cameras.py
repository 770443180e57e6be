"""The cameras of the suite: the active camera, RLBench's fixed cameras, and named camera sets.

The robot stands at the -x end of the table facing +x. As RLBench places them relative to
the table: ``front`` stands at the far (+x) end, about 1.1 m from the table centre and 0.8 m
above the surface, looking back at the robot; ``overhead`` looks down from 1.4 m; ``wrist``
rides on the Panda hand looking along the fingers. Every camera renders 128 x 128 RGB-D at
a 60 deg field of view (the authors' ``cam_active``: fx = 110.85 px, near 0.1 m, far 3.5 m).
"""

from __future__ import annotations

import math

from .viewpoints import WORKSPACE_CENTRE

IMAGE_SIZE = 128
"""Width and height of every camera image (px)."""
FOV = math.radians(60.0)
"""Vertical and horizontal field of view of every camera (rad)."""
NEAR, FAR = 0.01, 3.5
"""Clipping planes (m); the wrist camera needs the small near plane to see what is in the fingers."""

FRONT_EYE = (1.1, 0.0, 0.8)
"""Front camera position (m, world), looking at the workspace centre."""
OVERHEAD_EYE = (0.05, 0.0, 1.4)
"""Overhead camera position (m, world); offset 5 cm in x so the look-at has a defined up axis."""
WRIST_MOUNT_LINK = "camera_link"
"""Link of the Panda wrist-camera variant that carries the wrist camera."""
FIXED_TARGET = WORKSPACE_CENTRE
"""Where the front and overhead cameras look (m, world)."""

CAMERAS = ("active", "front", "overhead", "wrist")
"""Every camera a scene can render."""
CAMERA_SETS = {
    "active": ("active",),
    "front": ("front",),
    "overhead": ("overhead",),
    "wrist": ("wrist",),
    "front+wrist": ("front", "wrist"),
    "all": ("front", "overhead", "wrist"),
}
"""Named camera sets: one per method of the paper; ``all`` is the oracle's fused fixed views."""


def parse_camera_set(camera_set: str) -> tuple[str, ...]:
    """Camera names of a named set, or of a '+'-joined list of cameras; ValueError otherwise."""
    if camera_set in CAMERA_SETS:
        return CAMERA_SETS[camera_set]
    names = tuple(camera_set.split("+"))
    unknown = [n for n in names if n not in CAMERAS]
    if unknown or len(set(names)) != len(names) or not camera_set:
        raise ValueError(
            f"unknown camera set {camera_set!r}: use one of {sorted(CAMERA_SETS)} "
            f"or a '+'-joined list of distinct cameras from {CAMERAS}")
    return names
