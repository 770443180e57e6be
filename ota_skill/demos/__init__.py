"""Scripted demonstrations: the camera sweep + waypoint recorder, HDF5 storage and its cache."""

from .record import DemoEpisode, Frame, record_episode
from .storage import DemoStore, task_version

__all__ = ["DemoEpisode", "Frame", "record_episode", "DemoStore", "task_version"]
