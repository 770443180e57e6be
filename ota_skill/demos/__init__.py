"""Scripted demonstrations: the camera sweep + waypoint recorder, HDF5 storage and its cache."""

from .collection import collect
from .record import DemoEpisode, Frame, record_episode
from .storage import DemoStore, task_version

__all__ = ["DemoEpisode", "Frame", "collect", "record_episode", "DemoStore", "task_version"]
