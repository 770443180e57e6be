"""What every task must do (issue 3): construct, reset and step on CPU; same seed -> same scene;
spawn within its ranges; observe its state; the scripted demo succeeds; doing nothing does not;
evaluate returns (N,) bool entries. The tables below hold each task's particulars for these
shared checks; the rest (occlusion, success regions, what only one task does) lives in
tests/test_task_<name>.py."""

import math

import pytest
import torch
from mani_skill.utils.registration import REGISTERED_ENVS

import ota_skill.tasks as tasks
from ota_skill.evaluation import metrics
from ota_skill.sim import ActiveCameraEnv, Status
from ota_skill.sim.poses import to_local
from ota_skill.tasks import _grill as grill

from .conftest import hold_still, run_demo

ALL = sorted(tasks.TASK_IDS)

STATE = {
    "basketball_in_hoop": dict(ball_pose=(1, 7), stand_pose=(1, 7)),
    "meat_off_grill": dict(grill_pose=(1, 7), chicken_pose=(1, 7), steak_pose=(1, 7)),
    "meat_on_grill": dict(grill_pose=(1, 7), chicken_pose=(1, 7), steak_pose=(1, 7)),
    "open_drawer": dict(drawer_qpos=(1,), chest_pose=(1, 7)),
    "press_switch": dict(lever_qpos=(1,), switch_pose=(1, 7)),
    "put_rubbish_in_bin": dict(rubbish_pose=(1, 7), bin_pose=(1, 7), tomato_poses=(1, 14)),
    "take_money_out_safe": dict(notes_pose=(1, 7), safe_pose=(1, 7)),
    "unplug_charger": dict(charger_pose=(1, 7), panel_pose=(1, 7)),
}
"""The privileged state each task observes in state obs modes: obs key -> shape (num_envs = 1)."""
AT_RESET = {
    "basketball_in_hoop": dict(success=False),
    "meat_off_grill": dict(success=False, is_placed=False, is_released=True),
    "meat_on_grill": dict(success=False, is_placed=False, is_released=True),
    "open_drawer": dict(success=False),
    "press_switch": dict(success=False),
    "put_rubbish_in_bin": dict(success=False, rubbish_in_bin=False),
    "take_money_out_safe": dict(success=False, notes_in_placement=False, is_grasped=False),
    "unplug_charger": dict(success=False, charger_in_socket=True),
}
"""The boolean entries of each task's ``evaluate()`` right after a reset."""
SPAWNED = {"basketball_in_hoop": "stand", "meat_off_grill": "grill", "meat_on_grill": "grill", "open_drawer": "chest",
           "press_switch": "switch", "take_money_out_safe": "safe", "unplug_charger": "panel"}
"""The body a task puts at its sampled table pose (``SPAWN_XY``, ``YAW_RANGE``); put_rubbish_in_bin's task
base is not a body (tests/test_task_put_rubbish_in_bin.py checks it)."""
CHICKEN_TABLE = {"meat_off_grill": grill.GRATE_Z, "meat_on_grill": 0.0}
"""Grill-frame height of what the chicken starts on: the grate (off the grill) or the table (on)."""
DEMO_ENDS = {
    "basketball_in_hoop": lambda u: not u.agent.is_grasping(u.ball).any(),  # released: the net holds it
    "unplug_charger": lambda u: u.agent.is_grasping(u.charger).all(),  # pulled by friction, not attached
}
"""What a task's successful demo leaves behind, beyond success."""


@pytest.fixture(params=ALL)
def task(request):
    return request.param


@pytest.fixture
def env(task, make_env):
    return make_env(task, render_backend="none", obs_mode="state_dict")


def test_registered_ids_follow_the_naming_scheme():
    for name, env_id in tasks.TASK_IDS.items():
        assert env_id == "OTA-" + "".join(w.capitalize() for w in name.split("_")) + "-v1"


def test_max_steps_has_one_home():
    assert ActiveCameraEnv.MAX_STEPS == metrics.MAX_STEPS
    for env_id in tasks.TASK_IDS.values():
        assert REGISTERED_ENVS[env_id].max_episode_steps == metrics.MAX_STEPS


def test_same_seed_same_scene_and_seeds_differ(env, task):
    keys = STATE[task]

    def scene(seed):
        obs, _ = env.reset(seed=seed)
        return env.unwrapped.get_state(), torch.cat([obs["extra"][k].reshape(1, -1) for k in keys], -1)

    for seed, other in ((3, 4), (5, 6)):
        state, objects = scene(seed)
        other_state, other_objects = scene(other)
        again_state, again_objects = scene(seed)
        assert torch.equal(state, again_state) and torch.equal(objects, again_objects)
        assert not torch.allclose(state, other_state) and not torch.allclose(objects, other_objects)


@pytest.mark.parametrize("task", sorted(SPAWNED))
def test_spawns_within_its_ranges(env, task):
    cls = tasks.env_class(task)
    (xlo, ylo), (xhi, yhi) = cls.SPAWN_XY
    yaw_lo, yaw_hi = (getattr(cls, "MOUTH_YAW", 0.0) + d for d in cls.YAW_RANGE)
    body = getattr(env.unwrapped, SPAWNED[task])
    for seed in range(5):
        env.reset(seed=seed)
        p, q = body.pose.p[0], body.pose.q[0]
        yaw = 2 * math.atan2(float(q[3]), float(q[0]))
        assert xlo <= p[0] <= xhi and ylo <= p[1] <= yhi and abs(float(p[2])) < 1e-6
        assert yaw_lo - 1e-5 <= yaw <= yaw_hi + 1e-5


@pytest.mark.parametrize("task", sorted(CHICKEN_TABLE))
def test_the_chicken_starts_in_its_spawn_box(env, task):
    (xlo, ylo), (xhi, yhi) = tasks.env_class(task).CHICKEN_SPAWN
    for seed in range(5):
        env.reset(seed=seed)
        c = to_local(env.unwrapped.grill.pose, env.unwrapped.chicken.pose.p)[0]
        assert xlo - 1e-4 <= c[0] <= xhi + 1e-4 and ylo - 1e-4 <= c[1] <= yhi + 1e-4
        assert abs(c[2] - CHICKEN_TABLE[task] - grill.CHICKEN_HALF[2]) < 1e-4


def test_robot_clear_of_the_task_objects_at_reset(env):
    u = env.unwrapped
    robot = ("panda", "camera")
    for seed in range(8):
        env.reset(seed=seed)
        u.drive(u.agent.robot.get_qpos()[:, :7])
        for c in u.scene.px.get_contacts():
            names = [b.entity.name for b in c.bodies]
            if any(n.startswith(robot) for n in names) and not all(n.startswith(robot) for n in names):
                assert min(p.separation for p in c.points) > 0.0, (seed, names)


def test_evaluate_at_reset(env, task):
    env.reset(seed=0)
    ev = env.unwrapped.evaluate()
    for key, value in AT_RESET[task].items():
        assert ev[key].shape == (1,) and ev[key].dtype == torch.bool
        assert bool(ev[key][0]) == value, key


def test_observes_its_state_and_doing_nothing_does_not_succeed(env, task):
    obs, _ = env.reset(seed=0)
    for key, shape in STATE[task].items():
        assert obs["extra"][key].shape == shape, key
    for _ in range(2):
        info = hold_still(env, steps=1)
        assert int(info["execution_status"][0]) == Status.REACHED and not bool(info["interacted"][0])
    assert info["success"].shape == (1,) and info["success"].dtype == torch.bool
    assert not bool(info["success"][0]) and not bool(info["fail"][0])


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_scripted_demo_succeeds(env, task, seed):
    success, info = run_demo(env, seed)
    assert success, f"seed {seed}: status {info['execution_status'].tolist()}"
    ends = DEMO_ENDS.get(task)
    assert ends is None or ends(env.unwrapped)


@pytest.mark.parametrize("task", ALL)
def test_renders_every_camera(make_env, task):
    env = make_env(task, camera_set="front+overhead+wrist+active", render_backend="cpu")
    obs, _ = env.reset(seed=0)
    for cam in ("front", "overhead", "wrist", "active"):
        assert obs["sensor_data"][cam]["rgb"].shape == (1, 128, 128, 3)
        assert (obs["sensor_data"][cam]["depth"] > 0).any()
