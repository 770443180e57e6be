"""OTA-MeatOnGrill-v1: construction, seeding, the scripted demo, and the
occlusion (once the chicken lies on the grate, overhead cannot see it; front can)."""

from __future__ import annotations

import pytest
import torch

import ota_skill.tasks  # noqa: F401  (registers the environments)
from ota_skill.tasks import _grill as grill
from ota_skill.tasks.meat_on_grill import MeatOnGrillEnv

from .conftest import pixels_of, run_demo, step_pose

TASK = "meat_on_grill"


@pytest.fixture
def env(make_env):
    return make_env(TASK, render_backend="none", obs_mode="state_dict")


def test_constructs_resets_steps(env):
    obs, _ = env.reset(seed=0)
    assert {"grill_pose", "chicken_pose", "steak_pose"} <= set(obs["extra"])
    _, info = step_pose(env, env.unwrapped.agent.tcp.pose.raw_pose, torch.ones(1))
    assert int(info["execution_status"][0]) == 0


def test_same_seed_same_scene(env):
    def scene(seed):
        env.reset(seed=seed)
        u = env.unwrapped
        return torch.cat([u.grill.pose.raw_pose, u.chicken.pose.raw_pose, u.steak.pose.raw_pose], -1)

    assert torch.equal(scene(3), scene(3))
    assert not torch.allclose(scene(3), scene(4))


def test_spawn_within_ranges(env):
    u = env.unwrapped
    (xlo, ylo), (xhi, yhi) = MeatOnGrillEnv.SPAWN_XY
    (cxlo, cylo), (cxhi, cyhi) = MeatOnGrillEnv.CHICKEN_SPAWN
    for seed in range(5):
        env.reset(seed=seed)
        p, q = u.grill.pose.p[0], u.grill.pose.q[0]
        yaw = 2 * torch.atan2(q[3], q[0])
        assert xlo <= p[0] <= xhi and ylo <= p[1] <= yhi
        assert MeatOnGrillEnv.YAW_RANGE[0] - 1e-5 <= yaw <= MeatOnGrillEnv.YAW_RANGE[1] + 1e-5
        c = grill.to_local(u.grill.pose, u.chicken.pose.p)[0]
        assert cxlo - 1e-4 <= c[0] <= cxhi + 1e-4 and cylo - 1e-4 <= c[1] <= cyhi + 1e-4
        assert abs(c[2] - grill.CHICKEN_HALF[2]) < 1e-4
        assert grill.in_box(c[None], grill.TABLE_AREA)[0]


def test_robot_clear_of_the_grill_at_reset(env):
    u = env.unwrapped
    for seed in range(8):
        env.reset(seed=seed)
        u.drive(u.agent.robot.get_qpos()[:, :7])
        for c in u.scene.px.get_contacts():
            names = [b.entity.name for b in c.bodies]
            if any(n.endswith("grill") for n in names) and any(n.startswith(("panda", "camera")) for n in names):
                assert min(p.separation for p in c.points) > 0.0, (seed, names)


def test_evaluate_shapes(env):
    env.reset(seed=0)
    ev = env.unwrapped.evaluate()
    for key in ("success", "is_placed", "is_released"):
        assert ev[key].shape == (1,) and ev[key].dtype == torch.bool
    assert bool(ev["is_released"][0]) and not bool(ev["is_placed"][0]) and not bool(ev["success"][0])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_demo_succeeds(env, seed):
    success, info = run_demo(env, seed)
    assert success, {k: v.tolist() for k, v in info.items()}


@pytest.mark.parametrize("seed", [0, 1])
def test_overhead_loses_the_chicken_under_the_roof(make_env, seed):
    env = make_env("meat_on_grill", camera_set="front+overhead+wrist+active", render_backend="cpu")
    obs, _ = env.reset(seed=seed)
    # on the table the chicken is in the overhead view (the hand, parked above the workspace at the
    # start, can cover part of it: seed 1 shows 4 pixels), and hidden once it is under the roof
    assert pixels_of(env, obs, "overhead", "chicken") > 0 and pixels_of(env, obs, "front", "chicken") > 5
    success, _ = run_demo(env, seed)
    assert success
    obs = env.unwrapped.get_obs()
    assert pixels_of(env, obs, "overhead", "chicken") == 0
    assert pixels_of(env, obs, "front", "chicken") > 5
