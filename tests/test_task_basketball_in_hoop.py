"""OTA-BasketballInHoop-v1: construction, seeding, the scripted demo, and
the front camera's occlusion (it must never see the ball at reset)."""

from __future__ import annotations

import gymnasium as gym
import pytest
import torch

import ota_skill.tasks  # noqa: F401  (registers the environments)
from ota_skill.tasks.basketball_in_hoop import BasketballInHoopEnv

from .conftest import run_demo, step_pose

TASK = "basketball_in_hoop"
ENV_ID = "OTA-BasketballInHoop-v1"


@pytest.fixture
def env(make_env):
    return make_env(TASK, render_backend="none", obs_mode="state_dict")


def test_constructs_resets_steps(env):
    obs, _ = env.reset(seed=0)
    assert "ball_pose" in obs["extra"] and "stand_pose" in obs["extra"]
    _, info = step_pose(env, env.unwrapped.agent.tcp.pose.raw_pose, torch.ones(1))
    assert int(info["execution_status"][0]) == 0


def test_same_seed_same_scene(env):
    def scene(seed):
        env.reset(seed=seed)
        u = env.unwrapped
        return torch.cat([u.stand.pose.raw_pose, u.ball.pose.raw_pose], -1)

    assert torch.equal(scene(3), scene(3))
    assert not torch.allclose(scene(3), scene(4))


def test_spawn_within_ranges(env):
    u = env.unwrapped
    (xlo, ylo), (xhi, yhi) = BasketballInHoopEnv.SPAWN_XY
    yaw_lo, yaw_hi = BasketballInHoopEnv.YAW_RANGE
    for seed in range(5):
        env.reset(seed=seed)
        p, q = u.stand.pose.p[0], u.stand.pose.q[0]
        yaw = 2 * torch.atan2(q[3], q[0])
        assert xlo <= p[0] <= xhi and ylo <= p[1] <= yhi
        assert yaw_lo - 1e-5 <= yaw <= yaw_hi + 1e-5


def test_evaluate_shapes(env):
    env.reset(seed=0)
    ev = env.unwrapped.evaluate()
    assert ev["success"].shape == (1,) and ev["success"].dtype == torch.bool
    assert not bool(ev["success"][0]) and float(ev["ball_height_to_ring"][0]) < -0.1


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_scripted_demo_succeeds(env, seed):
    ok, info = run_demo(env, seed)
    assert ok, f"seed {seed}: status {info['execution_status'].tolist()}"
    assert not env.unwrapped.agent.is_grasping(env.unwrapped.ball).any()  # released: the net holds it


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
