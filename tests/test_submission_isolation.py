"""The policy runs in its own process: hangs, crashes and memory are stopped with a clear error; it sees only
what the contract gives it; what comes back is decoded without pickle."""

import re
import time

import numpy as np
import pytest
import torch

from ota_skill.submissions import Limits, RemotePolicy, SubmissionError, read_manifest, wire
from ota_skill.submissions.contract import visible
from tests.submission_kit import edit_manifest, make_submission

FAST = Limits(step_seconds=3, episode_seconds=60, start_seconds=600, memory_gb=2)
"""Tight limits for the tests (the start limit leaves room for importing torch on a machine whose cores are busy)."""


def remote(tmp_path, limits=FAST, **methods) -> RemotePolicy:
    """A RemotePolicy of the stay-put submission with `methods` replaced, on press_switch."""
    return RemotePolicy(read_manifest(make_submission(tmp_path / "sub", **methods)), "press_switch", limits)


def test_a_policy_that_sleeps_forever_is_stopped_within_its_step_limit(tmp_path):
    policy = remote(tmp_path, act="while True:\n    time.sleep(1)")
    policy.reset()
    t0 = time.monotonic()
    with pytest.raises(SubmissionError, match=r"episode 0, step 0, act\(\): no answer within the per-step limit "
                                              r"of 3 s; the policy process was stopped"):
        policy.act({})
    assert time.monotonic() - t0 < FAST.step_seconds + 5
    assert not policy._process.is_alive()


def test_the_episode_limit_stops_a_slow_policy_between_steps(tmp_path):
    limits = Limits(step_seconds=30, episode_seconds=3, start_seconds=600, memory_gb=2)
    policy = remote(tmp_path, limits, act="time.sleep(1.0)\nreturn torch.tensor([[0.0, 0, 0.2, 0, 1, 0, 0, 1]])")
    for _ in range(3):  # each episode has its own budget
        policy.reset()
        policy.act({})
    policy.reset()
    with pytest.raises(SubmissionError, match=r"episode 3, step [1-9], act\(\): no answer within the per-episode "
                                              r"limit of 3 s"):
        for _ in range(10):
            policy.act({})


@pytest.mark.parametrize("body, message", [
    ("os._exit(3)", re.escape("the policy process died: it exited with code 3")),
    ("os.kill(os.getpid(), 9)", re.escape("the policy process died: it was killed by SIGKILL (the system kills a "
                                          "process that runs out of memory so)")),
    ("return np.ones((8, 2 ** 30))", r"raised MemoryError: Unable to allocate 64.0 GiB .* \(the policy process may "
                                     r"use at most 2 GiB\)"),
])
def test_a_crash_or_running_out_of_memory_is_reported(tmp_path, body, message):
    policy = remote(tmp_path, act=body)
    policy.reset()
    with pytest.raises(SubmissionError, match=r"task 'press_switch', episode 0, step 0, act\(\): " + message):
        policy.act({})


def test_an_import_error_is_reported_with_its_traceback(tmp_path):
    sub = make_submission(tmp_path / "sub")
    (sub / "policy.py").write_text("import not_a_module_anywhere\n" + (sub / "policy.py").read_text())
    with pytest.raises(SubmissionError, match="import\\(\\): raised ModuleNotFoundError") as info:
        RemotePolicy(read_manifest(sub), "press_switch", FAST)
    assert "not_a_module_anywhere" in info.value.policy_traceback


SEEN = "raise KeyError(sorted(obs['sensor_data']['active']) + sorted(obs['extra']) + sorted(obs))"
"""A policy body that reports what it was given."""


@pytest.mark.parametrize("declared, images", [([], "'depth', 'rgb'"),
                                              (["segmentation"], "'depth', 'rgb', 'segmentation'")])
def test_a_non_privileged_policy_sees_segmentation_only_where_declared(tmp_path, make_env, declared, images):
    env = make_env("press_switch", camera_set="active", render_backend="cpu")
    obs, _ = env.reset(seed=0)
    assert "segmentation" in obs["sensor_data"]["active"]  # the evaluator's own observation has it
    sub = make_submission(tmp_path / "sub", act=SEEN)
    edit_manifest(sub, observations=declared)
    policy = RemotePolicy(read_manifest(sub), "press_switch", FAST)
    policy.bind(env)
    policy.reset()
    with pytest.raises(SubmissionError, match="raised KeyError") as info:
        policy.act(obs)
    assert (f"[{images}, 'camera', 'finger_qpos', 'gripper_open', 'phase', 'tcp_pose', 'agent', 'extra', "
            "'sensor_data', 'sensor_param']") in str(info.value)


def test_the_visible_observation_withholds_simulator_state():
    obs = {"agent": {"qpos": 1, "qvel": 2}, "extra": {"tcp_pose": 3, "drawer_qpos": 4}, "env_states": 5,
           "sensor_data": {"front": {"rgb": 6, "depth": 7, "segmentation": 8}}, "sensor_param": {"front": {}}}
    seen = visible(obs)
    assert seen == {"agent": {"qpos": 1, "qvel": 2}, "extra": {"tcp_pose": 3},
                    "sensor_data": {"front": {"rgb": 6, "depth": 7}}, "sensor_param": {"front": {}}}
    assert visible(obs, privileged=True) is obs


def test_the_wire_round_trips_arrays_and_refuses_anything_else():
    message = {"cmd": "act", "obs": {"rgb": torch.zeros(1, 4, 4, 3, dtype=torch.uint8), "x": np.arange(3.0)},
               "list": [1, "a", None, True]}
    back = wire.decode(wire.encode(message))
    assert back["obs"]["rgb"].dtype == np.uint8 and back["obs"]["rgb"].shape == (1, 4, 4, 3)
    assert back["obs"]["x"].tolist() == [0.0, 1.0, 2.0] and back["list"] == [1, "a", None, True]
    with pytest.raises(wire.WireError, match="cannot be sent"):
        wire.encode({"f": print})
    with pytest.raises(wire.WireError, match="cannot be sent"):
        wire.encode(torch.zeros(2, dtype=torch.bfloat16))
    data = wire.encode(message)
    for broken in (data[:-1], b"\x05" + data[1:], b"\x80\x04K\x01." + data):
        with pytest.raises(wire.WireError):
            wire.decode(broken)
