"""Cached demos in the formats the field's tools read (`python -m ota_skill.demos export`).

- `maniskill`: one ManiSkill trajectory file (HDF5 + JSON) per task, which ManiSkill's ``replay_trajectory`` replays
  and its trajectory datasets load, checked against the cache when written;
- `lerobot`: a LeRobot dataset (format v3.0: parquet with PNG frames, ``meta/info.json``), written from that file;
- `features`: the state vector and the picture both keep, which the submission adapter reads back.
"""

from .maniskill import DEFAULT_OBS_MODE, ExportError, export_maniskill, trajectory_path

FORMATS = ("maniskill", "lerobot")
"""The formats `python -m ota_skill.demos export --format` writes."""

__all__ = ["DEFAULT_OBS_MODE", "FORMATS", "ExportError", "export_maniskill", "trajectory_path"]
