"""Scripted demonstrations: the camera sweep + waypoint recorder, HDF5 storage and its cache (keyed by the code
behind a task's demos, `ota_skill.versions.task_version`).

The public names load on first use (`ota_skill.utils.lazy`), so ``python -m ota_skill.demos --help`` stays light."""
from typing import TYPE_CHECKING

from ota_skill.utils.lazy import lazy_names

if TYPE_CHECKING:
    from ota_skill.versions import task_version

    from .collection import collect
    from .record import DemoEpisode, Frame, record_demo
    from .storage import DemoStore

__all__ = ["DemoEpisode", "Frame", "collect", "record_demo", "DemoStore", "task_version"]
__getattr__ = lazy_names(__name__, {"task_version": "ota_skill.versions", "collect": ".collection",
                                    "DemoEpisode": ".record", "Frame": ".record", "record_demo": ".record",
                                    "DemoStore": ".storage"})
