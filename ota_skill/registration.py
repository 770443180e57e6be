"""The eight task ids in gymnasium's registry from ``import ota_skill``, without importing ManiSkill.

ManiSkill registers an id when the module of its env class is imported (``register_env``), and our
task modules pull in ManiSkill, SAPIEN and torch (seconds). So that ``import ota_skill`` stays cheap and
still makes ``gymnasium.make("OTA-PressSwitch-v1")`` work, as ``gymnasium.make("ota_skill:OTA-PressSwitch-v1")``
does in a fresh process, `register_placeholders` first registers each id with ManiSkill's spec (time
limit, ManiSkill's ``TimeLimitWrapper``, no env checker) and an entry point that imports
``ota_skill.tasks`` and hands over to ManiSkill's ``make``. ``ota_skill.tasks`` withdraws the
placeholders (every spec of these ids that ManiSkill has not registered) before its first task module
registers, so ManiSkill's own specs replace them without gymnasium's "Overriding environment" warning.
"""

from __future__ import annotations

import sys
from functools import partial

import gymnasium as gym
from gymnasium.envs.registration import WrapperSpec

from ota_skill.names import ENV_IDS
from ota_skill.protocol import MAX_STEPS

TASKS_MODULE = "ota_skill.tasks"
"""The package whose import registers the real (ManiSkill) specs."""
TIME_LIMIT = WrapperSpec("MSTimeLimit", entry_point="mani_skill.utils.registration:TimeLimitWrapper",
                         kwargs={"max_episode_steps": MAX_STEPS})
"""The wrapper ManiSkill's ``register_env`` adds to every spec (batched ``truncated``)."""


def _make(env_id: str, **kwargs):
    """A placeholder's entry point: register the real specs, then build the env as ManiSkill's spec does."""
    from mani_skill.utils.registration import make

    import ota_skill.tasks  # noqa: F401  (withdraws the placeholders, ManiSkill registers the real specs)

    return make(env_id, **kwargs)


def _make_vec(env_id: str, **kwargs):
    """A placeholder's vector entry point (ManiSkill's ``make_vec``)."""
    from mani_skill.utils.registration import make_vec

    import ota_skill.tasks  # noqa: F401

    return make_vec(env_id, **kwargs)


def qualified_id(env_id: str) -> str:
    """An id with the module that registers it, ``ota_skill:OTA-PressSwitch-v1``: what a file that another process
    makes the env from (a ManiSkill trajectory's json) records, since ``gymnasium.make`` imports that module first."""
    return env_id if ":" in env_id else f"{__name__.partition('.')[0]}:{env_id}"


def is_placeholder(spec: gym.envs.registration.EnvSpec) -> bool:
    """Whether a registry entry is one of ours (not yet replaced by ManiSkill's)."""
    return isinstance(spec.entry_point, partial) and spec.entry_point.func is _make


def register_placeholders() -> None:
    """Register every task id as a placeholder, unless the real specs are already registered."""
    if TASKS_MODULE in sys.modules:
        return
    for env_id in ENV_IDS.values():
        if env_id in gym.registry:
            continue
        gym.register(env_id, entry_point=partial(_make, env_id=env_id),
                     vector_entry_point=partial(_make_vec, env_id=env_id), max_episode_steps=MAX_STEPS,
                     disable_env_checker=True, additional_wrappers=(TIME_LIMIT,))
