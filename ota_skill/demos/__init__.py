"""Scripted demonstrations: the camera sweep + waypoint recorder, HDF5 storage and its cache (keyed by the code
behind a task's demos, `ota_skill.versions.task_version`)."""

from ota_skill.versions import task_version

from .collection import collect
from .record import DemoEpisode, Frame, record_demo
from .storage import DemoStore

__all__ = ["DemoEpisode", "Frame", "collect", "record_demo", "DemoStore", "task_version"]
