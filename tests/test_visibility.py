"""The target's visibility: demo waypoints assigned to objects by hand-made scenes, and known views of a real one."""

import numpy as np
import pytest
import torch

from ota_skill.evaluation.visibility import (
    Target,
    alone_pixels,
    camera_shares,
    demo_targets,
    nearest_object,
    task_objects,
)


def box_at(centre, half) -> tuple[np.ndarray, np.ndarray]:
    """An axis-aligned box as `visibility.Box`: world -> box transform and half extents."""
    to_box = np.eye(4)
    to_box[:3, 3] = -np.asarray(centre, dtype=float)
    return to_box, np.asarray(half, dtype=float)


BALL, HOOP, TABLE_TOP = Target("ball", 1), Target("hoop", 2), Target("crate", 3)
SCENE = {BALL: [box_at((0.0, 0.0, 0.05), (0.05, 0.05, 0.05))],
         HOOP: [box_at((0.5, 0.0, 0.30), (0.10, 0.10, 0.01))],
         TABLE_TOP: [box_at((0.0, 0.0, 0.05), (0.30, 0.30, 0.05)), box_at((0.0, 0.0, 0.5), (0.01, 0.01, 0.01))]}
"""A ball inside a bigger crate, and a hoop 0.5 m away."""


def test_nearest_object_prefers_the_smallest_box_it_is_inside():
    assert nearest_object(np.array([0.0, 0.0, 0.05]), SCENE) == BALL  # inside the ball and the crate
    assert nearest_object(np.array([0.5, 0.0, 0.35]), SCENE) == HOOP  # 4 cm above the hoop
    assert nearest_object(np.array([0.0, 0.0, 0.48]), SCENE) == TABLE_TOP  # by its second shape
    with pytest.raises(ValueError, match="no task object"):
        nearest_object(np.zeros(3), {})


def test_approach_grasp_carry_release_retreat():
    positions = np.array([[0.2, 0.0, 0.25], [0.0, 0.0, 0.05], [0.2, 0.0, 0.4], [0.5, 0.0, 0.4], [0.5, 0.0, 0.5]])
    opened = [True, False, False, True, True]  # pregrasp, grasp, lift, release (10 cm above the hoop), retreat
    assert nearest_object(positions[0], SCENE) == TABLE_TOP  # the pregrasp is nearer the crate, yet it approaches
    # what is grasped
    assert demo_targets(positions, opened, SCENE) == [BALL, BALL, HOOP, HOOP, HOOP]


def test_a_release_far_from_any_other_object_keeps_the_held_one():
    positions = np.array([[0.0, 0.0, 0.05], [1.0, 1.0, 0.3], [1.0, 1.0, 0.1]])
    assert demo_targets(positions, [False, False, True], SCENE) == [BALL, BALL, BALL]  # set down on the bare table


def test_without_a_grasp_each_waypoint_has_its_nearest_object_and_holding_keeps_it():
    positions = np.array([[0.0, 0.0, 0.05], [0.5, 0.0, 0.35]])
    assert demo_targets(positions, [True, True], SCENE) == [BALL, HOOP]  # pushes with open fingers
    assert demo_targets(positions, [False, False], SCENE) == [BALL, BALL]  # closed from the start: holds what it met


@pytest.fixture
def drawer(make_env):
    """open_drawer with every camera, reset at seed 0 (as tests/test_task_open_drawer.py)."""
    env = make_env("open_drawer", camera_set="front+overhead+wrist+active", render_backend="cpu")
    obs, _ = env.reset(seed=0)
    kf = env.unwrapped.demo_keyframes()[0]
    env.unwrapped.set_viewpoint(kf.view)
    target = next(t for t in task_objects(env.unwrapped) if t.name.endswith("drawer_bottom"))
    return env, env.unwrapped.get_obs(), target


def test_known_views_of_the_bottom_drawer(drawer):
    env, obs, target = drawer
    base = env.unwrapped
    cameras = ("front", "overhead", "wrist", "active")
    shares, alone = camera_shares(base, obs, target, cameras), alone_pixels(base, cameras, target)
    assert shares["overhead"] == 0.0 and alone["overhead"] > 100  # in the overhead frame, but hidden by the chest
    assert 0.0 < shares["active"] < 1.0  # the demo view sees the front, the chest hides the rest
    for c in cameras:  # hiding the other bodies only uncovers pixels
        assert int((obs["sensor_data"][c]["segmentation"] == target.seg_id).sum()) <= alone[c]


def test_measuring_changes_no_observation(drawer):
    env, obs, target = drawer
    base = env.unwrapped
    camera_shares(base, obs, target, ("front", "overhead", "wrist", "active"))
    again = base.get_obs()
    for c in ("front", "active"):
        for key in ("rgb", "depth", "segmentation"):
            assert torch.equal(again["sensor_data"][c][key], obs["sensor_data"][c][key]), (c, key)
