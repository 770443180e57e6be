"""ota-skill: active-camera ManiSkill tasks, the OTA agent and its benchmark."""
__version__ = "0.1.0"
