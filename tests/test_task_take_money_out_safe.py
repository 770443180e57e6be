"""OTA-TakeMoneyOutSafe-v1: construction, seeding, the scripted demo, the success condition
(placement area and nothing grasped) and the overhead camera's occlusion of the bottom shelf."""

from __future__ import annotations

import math

import pytest
import torch

from ota_skill.tasks.take_money_out_safe import TakeMoneyOutSafeEnv

from .conftest import pixels_of, run_demo, step_pose

TASK = "take_money_out_safe"


@pytest.fixture
def env(make_env):
    return make_env(TASK, render_backend="none", obs_mode="state_dict")


def test_constructs_resets_steps(env):
    obs, _ = env.reset(seed=0)
    assert "notes_pose" in obs["extra"] and "safe_pose" in obs["extra"]
    _, info = step_pose(env, env.unwrapped.agent.tcp.pose.raw_pose, torch.ones(1))
    assert int(info["execution_status"][0]) == 0 and not bool(info["interacted"][0])


def test_same_seed_same_scene(env):
    def scene(seed):
        env.reset(seed=seed)
        u = env.unwrapped
        return torch.cat([u.safe.pose.raw_pose, u.target.pose.raw_pose, u.place_local], -1)

    assert torch.equal(scene(3), scene(3))
    assert not torch.allclose(scene(3), scene(4))


def test_spawn_within_ranges(env):
    u = env.unwrapped
    (xlo, ylo), (xhi, yhi) = TakeMoneyOutSafeEnv.SPAWN_XY
    lo, hi = (TakeMoneyOutSafeEnv.MOUTH_YAW + d for d in TakeMoneyOutSafeEnv.YAW_RANGE)
    for seed in range(5):
        env.reset(seed=seed)
        p, q = u.safe.pose.p[0], u.safe.pose.q[0]
        yaw = 2 * math.atan2(float(q[3]), float(q[0]))
        assert xlo <= p[0] <= xhi and ylo <= p[1] <= yhi
        assert lo - 1e-5 <= yaw <= hi + 1e-5


def test_evaluate_shapes_and_initial_state(env):
    env.reset(seed=0)
    ev = env.unwrapped.evaluate()
    for key in ("success", "notes_in_placement", "is_grasped"):
        assert ev[key].shape == (1,) and ev[key].dtype == torch.bool
    assert not bool(ev["notes_in_placement"][0]) and not bool(ev["success"][0])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_scripted_demo_succeeds(env, seed):
    success, info = run_demo(env, seed)
    assert success, f"status {info['execution_status'].tolist()}"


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
