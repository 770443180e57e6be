"""ActiveCameraEnv through its two tasks: spaces, phases, seeding, save/restore, bad input."""

import math

import gymnasium as gym
import pytest
import torch
from mani_skill.utils.wrappers.gymnasium import CPUGymWrapper

import ota_skill.tasks as tasks
from ota_skill.sim import Phase, Status

TASKS = ["open_drawer", "press_switch"]


@pytest.fixture(params=TASKS)
def env(request, make_env):
    return make_env(request.param, render_backend="cpu")


def _view(theta_deg, phi_deg):
    return {"view": torch.deg2rad(torch.tensor([[theta_deg, phi_deg]]))}


def _hold_pose(env):
    """An act action that keeps the tool where it is, gripper open."""
    tcp = env.unwrapped.agent.tcp.pose.raw_pose
    return {"pose": torch.cat([tcp, torch.ones(1, 1)], -1)}


def test_observation_carries_active_camera_and_proprio(env):
    obs, _ = env.reset(seed=0)
    cam = obs["sensor_data"]["active"]
    assert cam["rgb"].shape == (1, 128, 128, 3) and cam["rgb"].dtype == torch.uint8
    assert cam["depth"].shape == (1, 128, 128, 1) and cam["segmentation"].shape == (1, 128, 128, 1)
    par = obs["sensor_param"]["active"]
    assert par["intrinsic_cv"].shape == (1, 3, 3) and par["extrinsic_cv"].shape == (1, 3, 4)
    extra = obs["extra"]
    assert extra["tcp_pose"].shape == (1, 7) and extra["camera"].shape == (1, 2)
    assert extra["finger_qpos"].shape == (1, 2) and float(extra["phase"][0]) == Phase.OBSERVE
    fx = float(par["intrinsic_cv"][0, 0, 0])
    assert math.isclose(fx, 64 / math.tan(math.radians(30)), rel_tol=1e-3)  # 60 deg field of view


def test_observations_match_their_space(env):
    wrapped = CPUGymWrapper(env.unwrapped)
    obs, _ = wrapped.reset(seed=1)
    assert wrapped.observation_space.contains(obs)
    obs, *_ = wrapped.step(_view(40, 30))
    assert wrapped.observation_space.contains(obs)


def test_observe_moves_only_the_camera_then_act_moves_the_arm(env):
    obs0, _ = env.reset(seed=0)
    qpos0 = env.unwrapped.agent.robot.get_qpos().clone()
    obs1, r, term, trunc, info = env.step(_view(50, 90))
    assert torch.allclose(env.unwrapped.agent.robot.get_qpos(), qpos0)
    assert not torch.equal(obs0["sensor_data"]["active"]["rgb"], obs1["sensor_data"]["active"]["rgb"])
    assert torch.allclose(obs1["extra"]["camera"], torch.deg2rad(torch.tensor([[50.0, 90.0]])), atol=1e-5)
    assert float(r[0]) == 0 and not bool(term[0]) and int(info["phase"][0]) == Phase.ACT
    tcp = env.unwrapped.agent.tcp.pose.raw_pose.clone()
    tcp[:, 2] += 0.05
    _, _, _, _, info = env.step({"pose": torch.cat([tcp, torch.ones(1, 1)], -1)})
    assert int(info["execution_status"][0]) == Status.REACHED
    assert abs(float(env.unwrapped.agent.tcp.pose.p[0, 2] - tcp[0, 2])) < 0.01
    assert int(info["phase"][0]) == Phase.OBSERVE and int(info["elapsed_steps"][0]) == 1


def test_episode_truncates_after_ten_act_steps(env):
    env.reset(seed=0)
    for step in range(10):
        env.step(_view(35, 0))
        _, _, term, trunc, _ = env.step(_hold_pose(env))
        assert not bool(term[0])
        assert bool(trunc[0]) == (step == 9)


def test_seeded_resets_are_reproducible(env):
    obs_a, _ = env.reset(seed=7)
    state_a = env.unwrapped.get_state()
    env.reset(seed=8)
    obs_b, _ = env.reset(seed=7)
    assert torch.allclose(state_a, env.unwrapped.get_state(), atol=1e-6)
    diff = (obs_a["sensor_data"]["active"]["rgb"].int() - obs_b["sensor_data"]["active"]["rgb"].int()).abs()
    assert diff.max() <= 1


def test_different_seeds_give_different_scenes(env):
    env.reset(seed=1)
    a = env.unwrapped.get_state()
    env.reset(seed=2)
    assert not torch.allclose(a, env.unwrapped.get_state())


def test_state_save_restore_returns_the_same_observation(env):
    env.reset(seed=3)
    env.step(_view(45, -60))
    state = env.unwrapped.get_state_dict()
    obs_before = env.unwrapped.get_obs()
    tcp = env.unwrapped.agent.tcp.pose.raw_pose.clone()
    tcp[:, 0] -= 0.05
    env.step({"pose": torch.cat([tcp, torch.zeros(1, 1)], -1)})
    env.step(_view(20, 100))
    env.unwrapped.set_state_dict(state)
    obs_after = env.unwrapped.get_obs()
    for key in ("tcp_pose", "camera", "phase", "gripper_open"):
        assert torch.allclose(obs_before["extra"][key], obs_after["extra"][key], atol=1e-4), key
    diff = (obs_before["sensor_data"]["active"]["rgb"].int() - obs_after["sensor_data"]["active"]["rgb"].int()).abs()
    assert diff.float().mean() < 1.0


def test_set_state_dict_takes_an_unbatched_state_as_maniskill_replay_passes_it(env):
    """`replay_trajectory --use-env-states` passes each step's state without the batch axis (numpy, from
    `dict_to_list_of_dicts`), which ManiSkill's scene accepts; so does the env's own part (phase, gripper, steps)."""
    from mani_skill.utils import common

    env.reset(seed=3)
    env.step(_view(45, -60))
    env.step({"pose": torch.cat([env.unwrapped.agent.tcp.pose.raw_pose, torch.zeros(1, 1)], -1)})
    before = common.to_numpy(env.unwrapped.get_state_dict())
    unbatched = common.index_dict_array(before, 0, inplace=False)
    assert unbatched["ota"]["phase"].shape == (1,)
    env.reset(seed=4)
    env.unwrapped.set_state_dict(unbatched)
    after = common.to_numpy(env.unwrapped.get_state_dict())
    assert env.unwrapped.phase == Phase.OBSERVE and not bool(env.unwrapped.gripper_open[0])
    for key, value in common.flatten_dict_keys(before).items():
        assert (abs(common.flatten_dict_keys(after)[key] - value) < 1e-5).all(), key


@pytest.mark.parametrize("action, message", [
    ({"view": torch.tensor([[0.0, 0.0]])}, "out of range"),
    ({"view": torch.tensor([[float("nan"), 0.0]])}, "NaN"),
    ({"view": torch.tensor([[0.6, 0.0, 1.0]])}, "shape"),
    ({"pose": torch.tensor([[0.0, 0.0, 0.2, 1, 0, 0, 0, 1]])}, "observe phase"),
])
def test_bad_observe_actions_raise(env, action, message):
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step(action)


@pytest.mark.parametrize("pose, message", [
    ([0.0, 0.0, float("nan"), 1, 0, 0, 0, 1], "NaN"),
    ([2.0, 0.0, 0.2, 1, 0, 0, 0, 1], "outside the workspace"),
    ([0.0, 0.0, 0.2, 0, 0, 0, 0, 1], "zero norm"),
    ([0.0, 0.0, 0.2, 1, 0, 0, 0, 2], "gripper_open"),
])
def test_bad_act_actions_raise(env, pose, message):
    env.reset(seed=0)
    env.step(_view(35, 0))
    with pytest.raises(ValueError, match=message):
        env.step({"pose": torch.tensor([pose])})
    with pytest.raises(ValueError, match="act phase"):
        env.step(_view(35, 0))


def test_unknown_task_and_camera_set_raise():
    with pytest.raises(ValueError, match="unknown task"):
        tasks.make("stack_blocks")
    with pytest.raises(ValueError, match="unknown camera set"):
        tasks.make("press_switch", camera_set="left_shoulder", render_backend="none")


def test_make_holds_the_render_context_and_the_next_env_renders_the_same():
    # SAPIEN drops its render context with the last env that uses it (6.5 s to build again with lavapipe);
    # tasks.make holds a render system per device, and an env made after every other was freed renders as before
    import gc

    import sapien

    def first_image():
        env = tasks.make("press_switch", render_backend="cpu")
        obs, _ = env.reset(seed=3)
        device = str(env.unwrapped._render_device)
        env.close()
        return obs["sensor_data"]["active"]["rgb"].clone(), device

    before, device = first_image()
    gc.collect()
    assert isinstance(tasks._RENDER_SYSTEMS[device], sapien.render.RenderSystem)
    after, _ = first_image()
    assert before.float().std() > 0 and torch.equal(before, after)


def test_fixed_camera_mode_skips_observe(make_env):
    env = make_env("press_switch", camera_set="front+wrist", render_backend="cpu")
    obs, _ = env.reset(seed=0)
    assert set(obs["sensor_data"]) == {"front", "wrist"}
    assert float(obs["extra"]["phase"][0]) == Phase.ACT
    with pytest.raises(ValueError, match="act phase"):
        env.step(_view(35, 0))
    _, _, _, _, info = env.step(_hold_pose(env))
    assert int(info["elapsed_steps"][0]) == 1 and int(info["phase"][0]) == Phase.ACT


class _RecordedCPUGymWrapper(CPUGymWrapper, gym.utils.RecordConstructorArgs):
    """CPUGymWrapper that records its constructor args, as gymnasium's checker needs to read env.spec."""

    def __init__(self, env):
        gym.utils.RecordConstructorArgs.__init__(self)
        CPUGymWrapper.__init__(self, env)


def test_gymnasium_env_checker_passes(make_env):
    from gymnasium.utils.env_checker import check_env
    env = make_env("press_switch", render_backend="cpu")
    check_env(_RecordedCPUGymWrapper(env.unwrapped), skip_render_check=True)


def test_robot_draws_the_wrist_camera_as_its_collision_box_and_starts_high(env):
    import sapien
    env.reset(seed=0)
    base = env.unwrapped
    link = base.agent.robot.links_map["camera_link"]._objs[0]
    shapes = link.entity.find_component_by_type(sapien.render.RenderBodyComponent).render_shapes
    assert [type(s).__name__ for s in shapes] == ["RenderShapeBox"]
    assert shapes[0].half_size == pytest.approx([0.010025, 0.0495, 0.0115])
    tcp = base.agent.tcp.pose.p[0]
    assert 0.4 < float(tcp[2]) < 0.5 and abs(float(tcp[0])) < 0.1  # REST_QPOS: gripper above the workspace
