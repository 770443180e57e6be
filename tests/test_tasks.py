"""What every task must do (issue 3): construct, reset and step on CPU; same seed -> same scene;
the scripted demo succeeds; doing nothing does not; evaluate returns (N,) bool success.
Task-specific checks (occlusion, success regions) live in tests/test_task_<name>.py."""

import pytest
import torch

import ota_skill.tasks as tasks

from .conftest import hold_still, run_demo

ALL = sorted(tasks.TASK_IDS)


@pytest.fixture(params=ALL)
def env(request, make_env):
    return make_env(request.param, render_backend="none", obs_mode="state_dict")


def test_registered_ids_follow_the_naming_scheme():
    for name, env_id in tasks.TASK_IDS.items():
        assert env_id == "OTA-" + "".join(w.capitalize() for w in name.split("_")) + "-v1"


def test_same_seed_same_scene_and_seeds_differ(env):
    env.reset(seed=5)
    a = env.unwrapped.get_state()
    env.reset(seed=6)
    b = env.unwrapped.get_state()
    env.reset(seed=5)
    assert torch.allclose(a, env.unwrapped.get_state(), atol=1e-6)
    assert not torch.allclose(a, b)


@pytest.mark.parametrize("seed", [0, 3])
def test_scripted_demo_succeeds(env, seed):
    success, info = run_demo(env, seed)
    assert success, f"status {info['execution_status'].tolist()}"


def test_doing_nothing_does_not_succeed(env):
    env.reset(seed=0)
    info = hold_still(env)
    assert info["success"].shape == (1,) and info["success"].dtype == torch.bool
    assert not bool(info["success"][0]) and not bool(info["fail"][0])


@pytest.mark.parametrize("task", ALL)
def test_renders_every_camera(make_env, task):
    env = make_env(task, camera_set="front+overhead+wrist+active", render_backend="cpu")
    obs, _ = env.reset(seed=0)
    for cam in ("front", "overhead", "wrist", "active"):
        assert obs["sensor_data"][cam]["rgb"].shape == (1, 128, 128, 3)
        assert (obs["sensor_data"][cam]["depth"] > 0).any()
