"""OTA-TakeMoneyOutSafe-v1: the seeded place point, the success condition (placement area and
nothing grasped) and the overhead camera's occlusion of the bottom shelf. Shared checks (seeding,
spawn ranges, state, evaluate at reset, the demo): tests/test_tasks.py."""

from __future__ import annotations

import pytest
import torch

from .conftest import pixels_of

TASK = "take_money_out_safe"


@pytest.fixture
def env(make_env):
    return make_env(TASK, render_backend="none", obs_mode="state_dict")


def test_place_point_is_seeded(env):
    def place(seed):
        env.reset(seed=seed)
        return env.unwrapped.place_local.clone()

    assert torch.equal(place(3), place(3))


def test_holding_the_bundle_over_the_placement_area_is_not_success(env):
    env.reset(seed=1)
    for kf in env.unwrapped.demo_keyframes()[:-1]:  # everything but the release
        env.step({"view": kf.view})
        info = env.step({"pose": torch.cat([kf.pose, kf.gripper_open[:, None]], -1)})[-1]
    assert bool(info["notes_in_placement"][0]) and bool(info["is_grasped"][0])
    assert not bool(info["success"][0])


def test_overhead_never_sees_the_bottom_bundle(make_env):
    env = make_env(TASK, camera_set="front+overhead+wrist+active", render_backend="cpu")
    for seed in (0, 1):
        obs, _ = env.reset(seed=seed)
        assert obs["sensor_data"]["overhead"]["rgb"].shape == (1, 128, 128, 3)
        assert pixels_of(env, obs, "overhead", "dollar_stack0") == 0
        env.unwrapped.set_viewpoint(env.unwrapped.demo_keyframes()[0].view)
        obs = env.unwrapped.get_obs()
        # the bundle covers ~25 px from 1.2 m away: the demo viewpoint sees it inside the shelf
        assert pixels_of(env, obs, "active", "dollar_stack0") > 5
