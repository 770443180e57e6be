"""OTA-MeatOnGrill-v1: construction, seeding, the scripted demo, a do-nothing episode and the
occlusion (once the chicken lies on the grate, overhead cannot see it; front can)."""

from __future__ import annotations

import gymnasium as gym
import pytest
import torch

import ota_skill.tasks  # noqa: F401  (registers the environments)
from ota_skill.tasks import _grill as grill
from ota_skill.tasks.meat_on_grill import MeatOnGrillEnv

from .conftest import run_demo

ENV_ID = "OTA-MeatOnGrill-v1"


@pytest.fixture(scope="module")
def env():
    e = gym.make(ENV_ID, render_backend="none", obs_mode="state_dict")
    yield e
    e.close()


def act(env, pose7: torch.Tensor, gripper_open: torch.Tensor):
    """One observe step (camera unchanged) then one act step; returns the act step's info."""
    env.step({"view": env.unwrapped.viewpoint})
    return env.step({"pose": torch.cat([pose7, gripper_open[:, None]], -1)})[-1]


def test_constructs_resets_steps(env):
    obs, _ = env.reset(seed=0)
    assert {"grill_pose", "chicken_pose", "steak_pose"} <= set(obs["extra"])
    tcp = env.unwrapped.agent.tcp.pose
    info = act(env, torch.cat([tcp.p, tcp.q], -1), torch.ones(1))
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


def test_do_nothing_does_not_succeed(env):
    env.reset(seed=0)
    for _ in range(2):
        tcp = env.unwrapped.agent.tcp.pose
        info = act(env, torch.cat([tcp.p, tcp.q], -1), torch.ones(1))
    assert not bool(info["success"][0]) and not bool(info["fail"][0])


def _chicken_pixels(env, obs, cam):
    ids = [i for i, o in env.unwrapped.segmentation_id_map.items() if getattr(o, "name", "").endswith("chicken")]
    seg = obs["sensor_data"][cam]["segmentation"]
    return int(sum((seg == i).sum() for i in ids))


@pytest.mark.parametrize("seed", [0, 1])
def test_overhead_loses_the_chicken_under_the_roof(make_env, seed):
    env = make_env("meat_on_grill", camera_set="front+overhead+wrist+active", render_backend="cpu")
    obs, _ = env.reset(seed=seed)
    # on the table the chicken is in the overhead view (the hand, parked above the workspace at the
    # start, can cover part of it: seed 1 shows 4 pixels), and hidden once it is under the roof
    assert _chicken_pixels(env, obs, "overhead") > 0 and _chicken_pixels(env, obs, "front") > 5
    success, _ = run_demo(env, seed)
    assert success
    obs = env.unwrapped.get_obs()
    assert _chicken_pixels(env, obs, "overhead") == 0
    assert _chicken_pixels(env, obs, "front") > 5
