"""OTA-BasketballInHoop-v1: the ball starts well below the ring, is carried by friction, and the
front camera's occlusion (it must never see the ball at reset). Shared checks: tests/test_tasks.py."""

from __future__ import annotations

import gymnasium as gym
import pytest
import torch

import ota_skill.tasks  # noqa: F401  (registers the environments)

TASK = "basketball_in_hoop"
ENV_ID = "OTA-BasketballInHoop-v1"


@pytest.fixture
def env(make_env):
    return make_env(TASK, render_backend="none", obs_mode="state_dict")


def test_ball_starts_below_the_ring(env):
    env.reset(seed=0)
    assert float(env.unwrapped.evaluate()["ball_height_to_ring"][0]) < -0.1


def test_ball_is_carried_by_friction(env):
    env.reset(seed=5)
    u = env.unwrapped
    for kf in u.demo_keyframes()[:3]:  # pregrasp, grasp, lift
        env.step({"view": kf.view})
        env.step({"pose": torch.cat([kf.pose, kf.gripper_open[:, None]], -1)})
    assert u.agent.is_grasping(u.ball).all()
    assert float(u.ball.pose.p[0, 2]) > u.RING_HEIGHT


@pytest.mark.slow
def test_front_camera_never_sees_the_ball():
    env = gym.make(ENV_ID, camera_set="front+active", render_backend="cpu")
    try:
        ball = env.unwrapped.ball.per_scene_id.item()
        for seed in range(3):
            env.reset(seed=seed)
            obs = env.step({"view": env.unwrapped.demo_keyframes()[0].view})[0]  # the demo viewpoint
            seg = obs["sensor_data"]
            assert seg["front"]["rgb"].shape == (1, 128, 128, 3)
            assert int((seg["front"]["segmentation"] == ball).sum()) == 0
            assert int((seg["active"]["segmentation"] == ball).sum()) > 0
    finally:
        env.close()
