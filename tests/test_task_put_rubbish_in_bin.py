"""OTA-PutRubbishInBin-v1: RLBench's rubbish / tomato swap and the task base's spawn range, the
success region and the wrist camera's occlusion (the bin is out of its view while the hand is at
the rubbish). Shared checks (seeding, state, evaluate at reset, the demo): tests/test_tasks.py."""

from __future__ import annotations

import math

import pytest
import torch
from mani_skill.utils.structs.pose import Pose

from ota_skill.sim.poses import rotate
from ota_skill.tasks.put_rubbish_in_bin import PutRubbishInBinEnv

from .conftest import pixels_of

TASK = "put_rubbish_in_bin"


@pytest.fixture
def env(make_env):
    return make_env(TASK, render_backend="none", obs_mode="state_dict")


def _slot_of(u, body) -> int:
    """Index of the ``SLOTS`` entry a body sits on (in the task base frame)."""
    base_p = u.bin.pose.p - rotate(u.bin.pose.q, torch.tensor([*PutRubbishInBinEnv.BIN_OFFSET, 0.0]))
    local = rotate(u.bin.pose.inv().q, body.pose.p - base_p)[0, :2]
    d = [float((local - torch.tensor(s)).norm()) for s in PutRubbishInBinEnv.SLOTS]
    assert min(d) < 1e-3
    return d.index(min(d))


def test_rubbish_swaps_with_the_tomatoes(env):
    u = env.unwrapped
    (xlo, ylo), (xhi, yhi) = PutRubbishInBinEnv.SPAWN_XY
    seen = set()
    for seed in range(12):
        env.reset(seed=seed)
        slots = [_slot_of(u, b) for b in (u.rubbish, *u.tomatoes)]
        assert sorted(slots) == [0, 1, 2]  # the three objects fill the three home positions
        seen.add(slots[0])
        q = u.bin.pose.q[0]
        assert abs(2 * math.atan2(float(q[3]), float(q[0]))) <= math.pi + 1e-5
        base = u.bin.pose.p[0, :2] - rotate(u.bin.pose.q, torch.tensor([*PutRubbishInBinEnv.BIN_OFFSET, 0.0]))[0, :2]
        assert xlo - 1e-5 <= base[0] <= xhi + 1e-5 and ylo - 1e-5 <= base[1] <= yhi + 1e-5
    assert seen == {0, 1, 2}


def test_success_region(env):
    env.reset(seed=0)
    u = env.unwrapped
    assert not bool(u.evaluate()["success"][0])
    inside = u.bin.pose.p + torch.tensor([[0.0, 0.0, 0.03]])
    u.rubbish.set_pose(Pose.create_from_pq(inside, u.bin.pose.q))
    assert bool(u.evaluate()["success"][0])


def test_wrist_does_not_see_the_bin_at_the_rubbish(make_env):
    env = make_env(TASK, camera_set="front+overhead+wrist+active", render_backend="cpu")
    for seed in (0, 1):
        env.reset(seed=seed)
        grasp, lift = env.unwrapped.demo_keyframes()[:2]
        for kf in (grasp, lift):
            env.step({"view": kf.view})
            obs = env.step({"pose": torch.cat([kf.pose, kf.gripper_open[:, None]], -1)})[0]
            assert obs["sensor_data"]["wrist"]["rgb"].shape == (1, 128, 128, 3)
            assert pixels_of(env, obs, "wrist", "bin") == 0
            assert pixels_of(env, obs, "front", "bin") > 50 and pixels_of(env, obs, "overhead", "bin") > 20
