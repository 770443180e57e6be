"""Shared fixtures: simulator environments are expensive (a first render costs seconds), so
tests share them per session through ``make_env``; each test resets what it uses."""

from __future__ import annotations

import os

import pytest
import torch

os.environ.setdefault("WANDB_MODE", "disabled")
torch.set_num_threads(1)

_ENVS: dict = {}


@pytest.fixture(scope="session")
def make_env():
    """make_env(task, **kwargs) -> a cached environment (kwargs must be hashable)."""
    import ota_skill.tasks as tasks

    def _make(task: str, **kwargs):
        key = (task, tuple(sorted(kwargs.items())))
        if key not in _ENVS:
            _ENVS[key] = tasks.make(task, **kwargs)
        return _ENVS[key]

    yield _make
    for env in _ENVS.values():
        env.close()
    _ENVS.clear()


@pytest.fixture
def one_seed_quick(monkeypatch):
    """quick's protocol pinned at 10 episodes x 1 training seed, which the leaderboard tests' rows are written
    for (a row with fewer seeds than its profile's protocol is partial, not ranked)."""
    from dataclasses import replace

    from ota_skill.training import profiles

    monkeypatch.setitem(profiles.PROFILES, "quick", replace(profiles.PROFILES["quick"], episodes=10, seeds=1))


def pytest_collection_modifyitems(config, items):
    """Skip tests marked ``gpu`` where CUDA is unavailable."""
    if torch.cuda.is_available():
        return
    skip = pytest.mark.skip(reason="needs a CUDA GPU")
    for item in items:
        if "gpu" in item.keywords:
            item.add_marker(skip)


def run_demo(env, seed: int):
    """Run a task's scripted demo on env (num_envs=1); returns (success, info of the last step)."""
    env.reset(seed=seed)
    base = env.unwrapped
    info = {}
    for kf in base.demo_keyframes():
        if base.observe_enabled:
            env.step({"view": kf.view})
        _, _, term, trunc, info = env.step({"pose": torch.cat([kf.pose, kf.gripper_open[:, None]], -1)})
        if bool(info["fail"][0]):
            break
    return bool(info["success"][0]), info


def step_pose(env, pose7: torch.Tensor, gripper_open: torch.Tensor, view: torch.Tensor | None = None):
    """One observe step (to `view`, default: the camera stays) then one act step; returns (obs, info) of the act."""
    env.step({"view": env.unwrapped.viewpoint if view is None else view})
    obs, _, _, _, info = env.step({"pose": torch.cat([pose7, gripper_open[:, None]], -1)})
    return obs, info


def hold_still(env, steps: int = 2):
    """`steps` episode steps that keep the camera and command the gripper's current pose, open; the last info."""
    info = {}
    for _ in range(steps):
        _, info = step_pose(env, env.unwrapped.agent.tcp.pose.raw_pose, torch.ones(env.unwrapped.num_envs))
    return info


def pixels_of(env, obs, camera: str, name: str) -> int:
    """Segmentation pixels of camera showing the objects (actors or links) whose name ends with `name`."""
    ids = [i for i, o in env.unwrapped.segmentation_id_map.items() if getattr(o, "name", "").endswith(name)]
    seg = obs["sensor_data"][camera]["segmentation"]
    return int(sum((seg == i).sum() for i in ids))
