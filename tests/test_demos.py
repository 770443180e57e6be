"""Scripted demos: the recorder's sweeps and keyframes, atomic storage, the cache, the CLI (success per task:
test_tasks.py)."""

import h5py
import numpy as np
import pytest
import torch

from ota_skill.demos import DemoStore, record_demo
from ota_skill.demos.__main__ import main as demos_main
from ota_skill.demos.record import STAGES, sweep


def test_sweep_moves_at_most_one_step_and_excludes_the_goal():
    start, goal = torch.tensor([[0.6, 0.0]]), torch.tensor([[0.7, -1.0]])
    views = sweep(start, goal, step=0.1)
    assert len(views) == 9
    path = torch.cat([start, *views, goal])
    assert (path[1:] - path[:-1]).abs().max() <= 0.1 + 1e-6


@pytest.fixture(scope="module")
def recorded(make_env):
    env = make_env("press_switch", render_backend="cpu")
    return record_demo(env, "press_switch", seed=4)


def test_recorded_demo_has_sweeps_and_keyframes(recorded):
    ep = recorded
    assert ep.success and ep.failure == ""
    stages = [STAGES[f.stage] for f in ep.frames]
    assert stages[0] == "initial" and stages.count("waypoint") == len(ep.waypoint_names) == 3
    keyframes = [f for f in ep.frames if f.keyframe]
    assert len(keyframes) == 2 * len(ep.waypoint_names)  # end of each viewpoint and waypoint stage
    assert ep.frames[1].rgb.shape == (128, 128, 3) and ep.frames[1].depth.shape == (128, 128, 1)
    assert len(ep.view_actions) == len(ep.pose_actions) == 3


def test_recorded_demo_keeps_frames_of_the_arm_motion(recorded):
    from ota_skill.agents.augment import keyframe_pairs
    f = recorded.frames
    pairs = keyframe_pairs(np.array([x.stage for x in f]), np.array([x.keyframe for x in f]),
                           np.array([x.waypoint for x in f]))
    assert all(p.motion for p in pairs)  # every waypoint's motion lasts more than MOTION_EVERY control steps
    for p in pairs:  # the arm is on its way at the first motion frame
        assert np.abs(f[p.motion[0]].tcp_pose[:3] - f[p.view].tcp_pose[:3]).max() > 1e-3
        assert STAGES[f[p.motion[0]].stage] == "motion" and not f[p.motion[0]].keyframe


def test_storage_round_trip_and_no_partial_files(recorded, tmp_path):
    store = DemoStore("press_switch", "test", tmp_path)
    path = store.write(recorded)
    assert [p.name for p in path.parent.iterdir()] == [path.name]  # no temp file left behind
    back = store.read(recorded.seed)
    assert back.success and len(back.frames) == len(recorded.frames)
    np.testing.assert_array_equal(back.frames[3].rgb, recorded.frames[3].rgb)
    np.testing.assert_allclose(back.frames[-1].state, recorded.frames[-1].state)
    assert store.successes() == [recorded.seed]


def test_failed_demo_is_stored_as_failure_without_frames(recorded, tmp_path):
    from dataclasses import replace
    store = DemoStore("press_switch", "test", tmp_path)
    store.write(replace(recorded, seed=99, success=False, failure="waypoint 0: execution status 1"))
    with h5py.File(store.path(99)) as f:
        assert not f.attrs["success"] and "rgb" not in f
    assert store.successes() == []


def test_write_killed_midway_leaves_no_file(recorded, tmp_path, monkeypatch):
    store = DemoStore("press_switch", "test", tmp_path)

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr("ota_skill.demos.storage.os.replace", boom)
    with pytest.raises(KeyboardInterrupt):
        store.write(recorded)
    assert not store.has(recorded.seed) and list(store.dir.iterdir()) == []


def test_cli_prints_success_count_and_reuses_the_cache(tmp_path, capsys):
    assert demos_main(["--task", "press_switch", "--episodes", "1", "--first-seed", "5", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "press_switch success: 1/1" in out and "recorded" in out
    demos_main(["--task", "press_switch", "--episodes", "1", "--first-seed", "5", "--out", str(tmp_path)])
    assert "cached" in capsys.readouterr().out


def test_a_demo_does_not_depend_on_the_seeds_recorded_before_it(tmp_path):
    # PhysX keeps contact state across resets: on one env, seed 6 after seed 5 differs from seed 6 alone
    from ota_skill.demos import collect, task_version
    from ota_skill.tasks import env_class
    collect("press_switch", 2, first_seed=5, root=tmp_path / "after", quiet=True)
    collect("press_switch", 1, first_seed=6, root=tmp_path / "alone", quiet=True)
    version = task_version(env_class("press_switch"))
    after, alone = (DemoStore("press_switch", version, tmp_path / d).read(6) for d in ("after", "alone"))
    assert after.success and len(after.frames) == len(alone.frames)
    for a, b in zip(after.frames, alone.frames):
        assert np.array_equal(a.state, b.state) and np.array_equal(a.tcp_pose, b.tcp_pose)


def test_cli_rejects_an_unknown_task(capsys):
    with pytest.raises(SystemExit):
        demos_main(["--task", "stack_blocks"])
    assert "unknown task" in capsys.readouterr().err


def test_task_version_ignores_docstrings_but_not_code():
    from ota_skill.versions import code_only
    a = 'def f():\n    """Doc."""\n    X = 1\n    """Attribute doc."""\n    return X\n'
    b = 'def f():\n    """Other doc."""\n    X = 1\n    return X\n'
    c = 'def f():\n    X = 2\n    return X\n'
    assert code_only(a) == code_only(b) != code_only(c)


def test_task_version_covers_shared_task_helpers(monkeypatch):
    # the meat tasks build their grill in ota_skill/tasks/_grill.py: editing it must re-key their demos
    from pathlib import Path

    import ota_skill.tasks as tasks
    from ota_skill.versions import task_version
    grill = Path(tasks.__file__).parent / "_grill.py"
    before = task_version(tasks.env_class("meat_off_grill"))
    original = Path.read_text
    monkeypatch.setattr(Path, "read_text", lambda self, *a, **k: original(self, *a, **k)
                        + ("\nEDITED = 1\n" if self == grill else ""))
    assert task_version(tasks.env_class("meat_off_grill")) != before


def test_demo_views_render_each_frame_once_and_read_back_the_same_pictures(recorded, make_env, tmp_path):
    from ota_skill.demos.views import DemoViews
    env = make_env("press_switch", camera_set="front+wrist", render_backend="cpu")
    frames = [0, 3, len(recorded.frames) - 1]
    fresh = DemoViews(env, None).observe(recorded, frames[::-1], ["wrist", "front"])  # uncached, other order
    first = DemoViews(env, tmp_path).observe(recorded, frames[:2], ["front", "wrist"])
    DemoViews(env, tmp_path).observe(recorded, frames, ["front"])  # one frame more: rendered and added
    held = DemoViews(None, tmp_path).observe(recorded, frames, ["front"])  # every frame held: no env needed
    with h5py.File(DemoViews(None, tmp_path).path("front", recorded.seed)) as f:
        assert f["frame"][()].tolist() == frames
    for group in ("sensor_data", "sensor_param"):
        for k, v in fresh[group]["front"].items():
            assert torch.equal(held[group]["front"][k], v.flip(0)), (group, k)
        for k, v in fresh[group]["wrist"].items():
            assert torch.equal(first[group]["wrist"][k], v.flip(0)[:2]), (group, k)
    assert held["sensor_data"]["front"]["rgb"].shape == (3, 128, 128, 3)
