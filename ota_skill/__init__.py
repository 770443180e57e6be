"""ota-skill: active-camera ManiSkill tasks, the OTA agent and its benchmark.

Importing it registers the eight task ids with gymnasium (``gymnasium.make("OTA-OpenDrawer-v1")``, or
``gymnasium.make("ota_skill:OTA-OpenDrawer-v1")`` with no import at all); ManiSkill, SAPIEN and torch
load only when an environment is made or ``ota_skill.tasks`` is imported (`ota_skill.registration`).
"""
__version__ = "0.1.0"

from ota_skill.registration import register_placeholders as _register_placeholders

_register_placeholders()
