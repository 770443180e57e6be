"""OTA-UnplugCharger-v1: the front camera's occlusion (it must never see the charger at reset).
Shared checks (seeding, spawn ranges, state, evaluate at reset, the demo): tests/test_tasks.py."""

from __future__ import annotations

import gymnasium as gym
import pytest

import ota_skill.tasks  # noqa: F401  (registers the environments)

ENV_ID = "OTA-UnplugCharger-v1"


@pytest.mark.slow
def test_front_camera_never_sees_the_charger():
    env = gym.make(ENV_ID, camera_set="front+overhead", render_backend="cpu")
    try:
        charger = env.unwrapped.charger.per_scene_id.item()
        for seed in range(3):
            obs, _ = env.reset(seed=seed)
            seg = obs["sensor_data"]
            assert seg["front"]["rgb"].shape == (1, 128, 128, 3)
            assert int((seg["front"]["segmentation"] == charger).sum()) == 0
            assert int((seg["overhead"]["segmentation"] == charger).sum()) > 0
    finally:
        env.close()
