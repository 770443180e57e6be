"""The executor: reachable targets are reached within 1 cm / 5 deg; unreachable ones are ik_failed, targets
below the table out_of_workspace (both invalid actions that end the episode); a motion blocked by contact is
not_reached and the episode goes on (unless the env executes strictly)."""

import math

import pytest
import torch
from mani_skill.utils.structs.pose import Pose

from ota_skill.sim import Status
from ota_skill.sim.executor import flip_about_tool_axis, rotation_error, slerp


@pytest.fixture
def env(make_env):
    env = make_env("press_switch", render_backend="none", obs_mode="state_dict", camera_set="front")
    env.reset(seed=0)
    return env


REST = [0.0, math.pi / 8, 0.0, -5 * math.pi / 8, 0.0, 3 * math.pi / 4, math.pi / 4]
CONFIGS = {  # joint configurations within the limits; their tool poses are reachable by construction
    "forward_high": [0.0, 0.3, 0.0, -1.6, 0.0, 1.9, math.pi / 4],
    "left_turned": [0.5, 0.3, 0.2, -2.2, 0.1, 2.6, 0.2],
    "tilted_back": [-0.3, 0.0, 0.0, -2.0, 0.0, 1.6, 1.2],
}


def _fk(env, q):
    """Tool pose of a joint configuration (the arm is put back afterwards)."""
    robot = env.unwrapped.agent.robot
    q_now = robot.get_qpos().clone()
    robot.set_qpos(torch.tensor([q + [0.04, 0.04]]))
    pose = Pose.create(env.unwrapped.agent.tcp.pose.raw_pose.clone())
    robot.set_qpos(q_now)
    return pose


@pytest.mark.parametrize("config", sorted(CONFIGS))
def test_reachable_targets_are_reached_within_1cm_5deg(env, config):
    target = _fk(env, CONFIGS[config])
    status = env.unwrapped.executor.execute(target, torch.ones(1, dtype=torch.bool))
    tcp = env.unwrapped.agent.tcp.pose
    assert int(status[0]) == Status.REACHED
    assert (tcp.p - target.p).norm() < 0.01
    rot = min(rotation_error(tcp.q, target.q).item(), rotation_error(tcp.q, flip_about_tool_axis(target).q).item())
    assert rot < math.radians(5)


def test_out_of_reach_target_is_ik_failed_and_the_arm_stays(env):
    qpos = env.unwrapped.agent.robot.get_qpos().clone()
    _, _, term, _, info = env.step({"pose": torch.tensor([[0.45, 0.45, 0.8, 0, 1, 0, 0, 1]])})
    assert int(info["execution_status"][0]) == Status.IK_FAILED
    assert bool(info["fail"][0]) and bool(term[0])
    assert torch.allclose(env.unwrapped.agent.robot.get_qpos()[:, :7], qpos[:, :7], atol=0.02)


def _above_start(env, z: float) -> torch.Tensor:
    """An act action: the start tool pose moved to height z (press_switch seed 0: the switch box is below)."""
    pose = env.unwrapped.agent.tcp.pose.raw_pose.clone()
    pose[:, 2] = z
    return torch.cat([pose, torch.ones(1, 1)], -1)


def test_target_below_the_table_is_out_of_workspace_and_the_arm_stays(env):
    qpos = env.unwrapped.agent.robot.get_qpos().clone()
    _, _, term, _, info = env.step({"pose": _above_start(env, -0.01)})
    assert int(info["execution_status"][0]) == Status.OUT_OF_WORKSPACE
    assert bool(info["fail"][0]) and bool(term[0])
    assert torch.allclose(env.unwrapped.agent.robot.get_qpos()[:, :7], qpos[:, :7], atol=0.02)


def test_blocked_motion_is_recorded_and_the_episode_goes_on(env):
    start = env.unwrapped.agent.tcp.pose.raw_pose.clone()
    _, _, term, _, info = env.step({"pose": _above_start(env, 0.02)})  # into the switch box
    assert int(info["execution_status"][0]) == Status.NOT_REACHED
    assert env.unwrapped.agent.tcp.pose.p[0, 2] > 0.05  # stopped on the box
    assert not bool(info["fail"][0]) and not bool(term[0])
    _, _, term, _, info = env.step({"pose": torch.cat([start, torch.ones(1, 1)], -1)})  # back up: a second act step
    assert int(info["execution_status"][0]) == Status.REACHED and not bool(term[0])


def test_strict_execution_ends_the_episode_on_a_blocked_motion(make_env):
    env = make_env("press_switch", render_backend="none", obs_mode="state_dict", camera_set="front",
                   strict_execution=True)
    env.reset(seed=0)
    _, _, term, _, info = env.step({"pose": _above_start(env, 0.02)})
    assert int(info["execution_status"][0]) == Status.NOT_REACHED
    assert bool(info["fail"][0]) and bool(term[0])


def test_gripper_closes_after_the_arm_arrives(env):
    tcp = env.unwrapped.agent.tcp.pose.raw_pose
    env.step({"pose": torch.cat([tcp, torch.zeros(1, 1)], -1)})
    assert env.unwrapped.agent.robot.get_qpos()[0, -2:].sum() < 0.01
    assert not bool(env.unwrapped.gripper_open[0])


def test_slerp_endpoints_and_midpoint():
    q0 = torch.tensor([[1.0, 0, 0, 0]])
    q1 = torch.tensor([[math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)]])  # 90 deg about z
    assert torch.allclose(slerp(q0, q1, torch.zeros(1)), q0, atol=1e-6)
    assert torch.allclose(slerp(q0, q1, torch.ones(1)), q1, atol=1e-6)
    mid = slerp(q0, q1, torch.full((1,), 0.5))
    assert math.isclose(rotation_error(q0, mid).item(), math.pi / 4, abs_tol=1e-5)


def test_of_the_two_symmetric_grasps_the_one_nearer_in_joints_is_taken(make_env):
    # open_drawer seed 2: the handle grasp's twin needs the tool turned 0.3 rad more than the target, but the
    # target needs the wrist turned the long way (a joint moving 3 rad against the twin's 1.9)
    env = make_env("open_drawer", render_backend="none", obs_mode="state_dict")
    env.reset(seed=2)
    u = env.unwrapped
    kf = u.demo_keyframes()[0]
    target = Pose.create_from_pq(kf.pose[:, :3], kf.pose[:, 3:7])
    twin, q0 = flip_about_tool_axis(target), u.agent.robot.get_qpos()
    tcp = u.agent.tcp.pose.q
    assert float(rotation_error(tcp, target.q)[0]) < float(rotation_error(tcp, twin.q)[0])
    (q_target, _), (q_twin, _) = u.executor.solve_ik(target, q0), u.executor.solve_ik(twin, q0)
    assert (q_twin - q0[:, :7]).abs().max() < (q_target - q0[:, :7]).abs().max()
    assert torch.allclose(u.executor.choose_grasp(target, q0).q, twin.q)
