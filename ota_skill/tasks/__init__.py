"""The eight viewpoint-constrained tasks, registered as ``OTA-<Name>-v1`` on import."""

from __future__ import annotations

import gymnasium as gym
import sapien
from mani_skill.render.utils import can_render
from mani_skill.utils.registration import REGISTERED_ENVS

from ota_skill.names import ENV_IDS


def _withdraw_placeholders() -> None:
    """Remove ``import ota_skill``'s placeholders (`ota_skill.registration`) from gymnasium's registry: the specs of
    our ids that ManiSkill has not registered. ManiSkill's own specs, registered below, take their place."""
    for env_id in ENV_IDS.values():
        if env_id not in REGISTERED_ENVS:
            gym.registry.pop(env_id, None)


_withdraw_placeholders()

# registers the environments, now that the placeholders have given way
from . import (  # noqa: E402, F401
    basketball_in_hoop,
    meat_off_grill,
    meat_on_grill,
    open_drawer,
    press_switch,
    put_rubbish_in_bin,
    take_money_out_safe,
    unplug_charger,
)

TASK_IDS = ENV_IDS
"""Task name -> registered environment id (`ota_skill.names.ENV_IDS`)."""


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


_RENDER_SYSTEMS: dict[str, object] = {}
"""One SAPIEN render system per render device, held for the life of the process (see `make`)."""


def make(task: str, **kwargs) -> gym.Env:
    """``gymnasium.make`` for a task name or id, with a clear error for an unknown task.

    The first env of a process also keeps a render system of its device alive: SAPIEN tears its render
    context down with the last env that uses it, and the next env then builds it again (6.5 s with lavapipe
    on 2 cores, against 0.2 s while one is held), which a trainer followed by an evaluation would pay per run.
    """
    env = gym.make(env_id(task), **kwargs)
    device = env.unwrapped._render_device
    if str(device) not in _RENDER_SYSTEMS and can_render(device):
        _RENDER_SYSTEMS[str(device)] = sapien.render.RenderSystem(device)
    return env
