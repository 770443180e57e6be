"""Episode videos and ManiSkill's RecordEpisode: short episodes whose files decode with the frames expected."""

import gymnasium as gym
import h5py
import imageio_ffmpeg
import numpy as np
import pytest
import torch
from mani_skill.trajectory.dataset import load_h5_data
from mani_skill.trajectory.utils import dict_to_list_of_dicts

from ota_skill.evaluation.evaluator import run_episode
from ota_skill.evaluation.recording import ACTION_WIDTH, PhaseActions, record_with_maniskill
from ota_skill.evaluation.videos import SCENE_SIZE, EpisodeVideo
from ota_skill.protocol import EVAL_SEED_BASE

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
    rec.step({"view": kf.view})
    rec.step({"pose": torch.cat([kf.pose, kf.gripper_open[:, None]], -1)})
    rec.close()
    with h5py.File(tmp_path / "traj.h5") as f:
        actions = f["traj_0/actions"][:]
        states = dict_to_list_of_dicts(load_h5_data(f["traj_0/env_states"]))
        assert actions.shape == (2, ACTION_WIDTH) and len(states) == 3
        assert np.isnan(actions[0, 2:]).all() and np.allclose(actions[0, :2], kf.view[0].numpy())
        assert np.isnan(actions[1, :2]).all() and np.allclose(actions[1, 2:9], kf.pose[0].numpy())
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
