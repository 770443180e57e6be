"""OTA-MeatOffGrill-v1: the occlusion (overhead and wrist never see the chicken at reset; front and
the demo view do). Shared checks, the chicken's spawn box included: tests/test_tasks.py."""

from __future__ import annotations

import pytest

from .conftest import pixels_of


@pytest.mark.parametrize("seed", [0, 1])
def test_only_front_and_the_demo_view_see_the_chicken(make_env, seed):
    env = make_env("meat_off_grill", camera_set="front+overhead+wrist+active", render_backend="cpu")
    obs, _ = env.reset(seed=seed)
    assert pixels_of(env, obs, "overhead", "chicken") == 0
    assert pixels_of(env, obs, "wrist", "chicken") == 0
    assert pixels_of(env, obs, "front", "chicken") > 5
    grasp = next(kf for kf in env.unwrapped.demo_keyframes() if kf.name == "grasp")
    env.unwrapped.set_viewpoint(grasp.view)
    assert pixels_of(env, env.unwrapped.get_obs(), "active", "chicken") > 5
