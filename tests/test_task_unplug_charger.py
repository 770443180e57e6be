"""OTA-UnplugCharger-v1: construction, seeding, the scripted demo, and the
front camera's occlusion (it must never see the charger at reset)."""

from __future__ import annotations

import gymnasium as gym
import pytest
import torch

import ota_skill.tasks  # noqa: F401  (registers the environments)
from ota_skill.tasks.unplug_charger import UnplugChargerEnv

from .conftest import run_demo, step_pose

TASK = "unplug_charger"
ENV_ID = "OTA-UnplugCharger-v1"


@pytest.fixture
def env(make_env):
    return make_env(TASK, render_backend="none", obs_mode="state_dict")


def test_constructs_resets_steps(env):
    obs, _ = env.reset(seed=0)
    assert "charger_pose" in obs["extra"] and "panel_pose" in obs["extra"]
    _, info = step_pose(env, env.unwrapped.agent.tcp.pose.raw_pose, torch.ones(1))
    assert int(info["execution_status"][0]) == 0


def test_same_seed_same_scene(env):
    def scene(seed):
        env.reset(seed=seed)
        u = env.unwrapped
        return torch.cat([u.panel.pose.raw_pose, u.charger.pose.raw_pose], -1)

    assert torch.equal(scene(3), scene(3))
    assert not torch.allclose(scene(3), scene(4))


def test_spawn_within_ranges(env):
    u = env.unwrapped
    (xlo, ylo), (xhi, yhi) = UnplugChargerEnv.SPAWN_XY
    yaw_lo, yaw_hi = UnplugChargerEnv.YAW_RANGE
    for seed in range(5):
        env.reset(seed=seed)
        p, q = u.panel.pose.p[0], u.panel.pose.q[0]
        yaw = 2 * torch.atan2(q[3], q[0])
        assert xlo <= p[0] <= xhi and ylo <= p[1] <= yhi
        assert yaw_lo - 1e-5 <= yaw <= yaw_hi + 1e-5


def test_evaluate_shapes(env):
    env.reset(seed=0)
    ev = env.unwrapped.evaluate()
    for key in ("success", "charger_in_socket"):
        assert ev[key].shape == (1,) and ev[key].dtype == torch.bool
    assert bool(ev["charger_in_socket"][0]) and not bool(ev["success"][0])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_scripted_demo_succeeds(env, seed):
    ok, info = run_demo(env, seed)
    assert ok, f"seed {seed}: status {info['execution_status'].tolist()}"
    assert env.unwrapped.agent.is_grasping(env.unwrapped.charger).all()  # pulled by friction, not attached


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
