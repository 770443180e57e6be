"""Episode videos and ManiSkill's RecordEpisode: short episodes whose files decode with the frames expected."""

import json
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import h5py
import imageio_ffmpeg
import numpy as np
import pytest
import torch
from mani_skill.trajectory.dataset import load_h5_data
from mani_skill.trajectory.utils import dict_to_list_of_dicts
from mani_skill.utils.wrappers.flatten import FlattenActionSpaceWrapper

from ota_skill.evaluation.evaluator import run_episode
from ota_skill.evaluation.recording import ACTION_WIDTH, PhaseActions, record_with_maniskill
from ota_skill.evaluation.videos import SCENE_SIZE, EpisodeVideo
from ota_skill.protocol import EVAL_SEED_BASE
from ota_skill.sim.actions import FLAT_ACTION, FLAT_POSE, FLAT_VIEW

EVERY = 10
"""Control steps per motion frame in these tests (fewer renders than the default)."""


class TwoSteps:
    """Goes to the first demo waypoint, then asks for an unreachable target: two act steps, then the episode ends."""

    camera_set = "active"

    def __init__(self, env):
        self.env = env.unwrapped

    def reset(self):
        self.first = self.env.demo_keyframes()[0]
        self.t = 0

    def observe(self, obs):
        return self.first.view

    def act(self, obs):
        self.t += 1
        if self.t == 1:
            return torch.cat([self.first.pose, self.first.gripper_open[:, None]], -1)
        return torch.tensor([[0.5, 0.5, 0.85, 0, 1, 0, 0, 1]])


@pytest.fixture
def env(make_env):
    return make_env("press_switch", render_backend="cpu", render_mode="rgb_array")


@pytest.fixture
def control_steps(env, monkeypatch):
    """Control steps of each act phase, counted by the env's own drive (its hook still runs)."""
    base, counts = env.unwrapped, []
    drive, step = base.drive, base.step

    def counting_step(action):
        if isinstance(action, dict) and "pose" in action:
            counts.append(0)
        return step(action)

    def counting_drive(q):
        counts[-1] += 1
        drive(q)
    monkeypatch.setattr(base, "step", counting_step)
    monkeypatch.setattr(base, "drive", counting_drive)
    return counts


def frames_of(path) -> tuple[tuple[int, int], int]:
    """(width, height) and the number of frames of a video, decoded by ffmpeg."""
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    return meta["size"], sum(1 for _ in reader)


def test_an_episode_video_has_a_frame_per_phase_and_the_motion(env, control_steps, tmp_path):
    path = tmp_path / "episode.mp4"
    record = run_episode(env, TwoSteps(env), EVAL_SEED_BASE, EpisodeVideo(path, "press_switch", every=EVERY))
    assert record.end == "execution_failure" and record.length == 2 and len(control_steps) == 2
    # reset; per act step: after the observe phase, every EVERY-th control step, after the act
    expected = 1 + sum(1 + c // EVERY + 1 for c in control_steps)
    assert control_steps[0] >= EVERY  # the arm's motion is filmed
    assert frames_of(path) == ((2 * SCENE_SIZE, SCENE_SIZE), expected)  # the scene beside the active camera
    assert env.unwrapped.on_control_step is None  # the hook is given back
    assert list(tmp_path.glob(".*.tmp")) == []


def test_filming_changes_no_result(env, tmp_path):
    plain = run_episode(env, TwoSteps(env), EVAL_SEED_BASE)
    filmed = run_episode(env, TwoSteps(env), EVAL_SEED_BASE, EpisodeVideo(tmp_path / "e.mp4", "press_switch",
                                                                          every=EVERY))
    assert filmed == plain


class Keep(gym.Wrapper):
    """Leaves the shared env open when the recorder closes."""

    def close(self):
        pass


def test_maniskill_record_episode_saves_trajectory_and_motion_video(env, control_steps, tmp_path):
    rec = record_with_maniskill(Keep(env), str(tmp_path), every=EVERY, trajectory_name="traj", save_trajectory=True,
                         save_video=True, video_fps=10)
    rec.reset(seed=EVAL_SEED_BASE)
    kf = env.unwrapped.demo_keyframes()[0]
    tcp_at_reset = env.unwrapped.agent.tcp.pose.raw_pose[0].numpy().copy()
    pose = torch.cat([kf.pose, kf.gripper_open[:, None]], -1)
    rec.step({"view": kf.view})
    rec.step({"pose": pose})
    rec.close()
    with h5py.File(tmp_path / "traj.h5") as f:
        actions = f["traj_0/actions"][:]
        states = dict_to_list_of_dicts(load_h5_data(f["traj_0/env_states"]))
        assert actions.shape == (2, ACTION_WIDTH) and len(states) == 3
    # each row as ManiSkill's replay_trajectory reads it: FlattenActionSpaceWrapper over the env's Dict space
    observe, act = (FlattenActionSpaceWrapper(Keep(env)).action(a) for a in actions)
    assert np.allclose(observe["view"], kf.view.numpy()) and np.allclose(act["pose"], pose.numpy())
    assert np.isfinite(actions).all()  # the phase not acting holds its values: no NaN for a learner to meet
    assert np.allclose(observe["pose"], np.r_[tcp_at_reset, 1.0][None], atol=1e-6)  # the arm held at reset
    assert np.allclose(act["view"], kf.view.numpy())  # the camera held where the observe phase put it
    # its first frame, one per env step, and one every EVERY control steps of the act phase
    assert frames_of(tmp_path / "0.mp4")[1] == 1 + 2 + control_steps[0] // EVERY
    assert env.unwrapped.on_control_step is None
    replay = PhaseActions(Keep(env))  # the stored rows, stepped from the same seed, reach the recorded state
    replay.reset(seed=EVAL_SEED_BASE)
    for a in actions:
        replay.step(a[None])
    now = env.unwrapped.get_state_dict()
    for kind in ("actors", "articulations"):
        for name, value in states[-1][kind].items():
            assert np.array_equal(np.asarray(value).reshape(-1), now[kind][name].cpu().numpy().reshape(-1)), name


REPO = Path(__file__).resolve().parents[1]


def test_a_recorded_env_id_makes_the_env_in_a_fresh_process(env, tmp_path):
    """The json's env id names the module that registers it (``ota_skill:OTA-...``), so `replay_trajectory`, which
    imports only ManiSkill's envs before ``gymnasium.make(env_id, **env_kwargs)``, builds the env."""
    rec = record_with_maniskill(Keep(env), str(tmp_path), trajectory_name="traj", save_trajectory=True,
                                save_video=False)
    rec.reset(seed=EVAL_SEED_BASE)
    rec.step({"view": env.unwrapped.viewpoint})
    rec.close()
    info = json.loads((tmp_path / "traj.json").read_text())["env_info"]
    assert info["env_id"] == "ota_skill:OTA-PressSwitch-v1"
    code = ("import gymnasium, json, sys\n"
            "import mani_skill.envs\n"
            "info = json.load(open(sys.argv[1]))['env_info']\n"
            "env = gymnasium.make(info['env_id'], **{**info['env_kwargs'], 'render_backend': 'none', "
            "'obs_mode': 'state'})\n"
            "print(type(env.unwrapped).__name__, env.unwrapped.spec.id)")
    proc = subprocess.run([sys.executable, "-c", code, str(tmp_path / "traj.json")], cwd=tmp_path, text=True,
                          capture_output=True, env={**os.environ, "PYTHONPATH": str(REPO)}, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split()[-2:] == ["PressSwitchEnv", "OTA-PressSwitch-v1"], proc.stdout


def test_the_flat_action_is_the_dict_space_flattened_as_gymnasium_and_maniskill_do(env):
    space = env.unwrapped.single_action_space
    pose, view = np.arange(8, dtype=np.float32), np.array([8, 9], dtype=np.float32)
    assert np.array_equal(gym.spaces.utils.flatten(space, {"view": view, "pose": pose}), np.arange(10))
    assert (FLAT_ACTION[FLAT_POSE], FLAT_ACTION[FLAT_VIEW]) == (("x", "y", "z", "qw", "qx", "qy", "qz",
                                                                "gripper_open"), ("theta", "phi"))
    box = PhaseActions(Keep(env)).single_action_space
    assert np.array_equal(box.low[FLAT_POSE], space["pose"].low) and np.array_equal(box.high[FLAT_VIEW],
                                                                                    space["view"].high)
