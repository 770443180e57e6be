"""The eight viewpoint-constrained tasks, registered as ``OTA-<Name>-v1`` on import."""

from __future__ import annotations

import gymnasium as gym
from mani_skill.utils.registration import REGISTERED_ENVS

from . import basketball_in_hoop, meat_off_grill, meat_on_grill, open_drawer, press_switch, put_rubbish_in_bin, take_money_out_safe, unplug_charger  # noqa: F401  (registers the environments)

TASK_IDS = {
    "basketball_in_hoop": "OTA-BasketballInHoop-v1",
    "meat_off_grill": "OTA-MeatOffGrill-v1",
    "meat_on_grill": "OTA-MeatOnGrill-v1",
    "open_drawer": "OTA-OpenDrawer-v1",
    "press_switch": "OTA-PressSwitch-v1",
    "unplug_charger": "OTA-UnplugCharger-v1",
    "take_money_out_safe": "OTA-TakeMoneyOutSafe-v1",
    "put_rubbish_in_bin": "OTA-PutRubbishInBin-v1",
}
"""Task name -> registered environment id."""


def env_id(task: str) -> str:
    """Registered id of a task name (or id); ValueError for an unknown task."""
    if task in TASK_IDS:
        return TASK_IDS[task]
    if task in TASK_IDS.values():
        return task
    raise ValueError(f"unknown task {task!r}: use one of {sorted(TASK_IDS)}")


def env_class(task: str) -> type:
    """The environment class of a task name or id."""
    return REGISTERED_ENVS[env_id(task)].cls


def make(task: str, **kwargs) -> gym.Env:
    """``gymnasium.make`` for a task name or id, with a clear error for an unknown task."""
    return gym.make(env_id(task), **kwargs)
