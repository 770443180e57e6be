"""Where each task's robot stands (issue 28): every demo keyframe of seeds 0-49 within ``reach.REACH`` of the
shoulder, the resting robot clear of every object, the rest pose holding the hand where ``REST_QPOS`` holds it
from ManiSkill's base, the NBV workspace where the arm is, and the committed count of the full 30 demos per
task. One env per task, reset over the seeds without rendering (about 1 s a task)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
import torch
from mani_skill.utils.structs.pose import Pose

import ota_skill.tasks as tasks
from ota_skill.sim import ActiveCameraEnv, robot
from ota_skill.sim.executor import rotation_error
from ota_skill.tasks import reach

ALL = sorted(tasks.TASK_IDS)
REPO = Path(__file__).resolve().parents[1]
DEMO_SUCCESS = REPO / "benchmarks" / "results" / "demo_success.csv"
"""The full demo count per task, as `benchmarks/demo_success.py` recorded it."""
MIN_DEMOS = 28
"""Successful scripted demos of the 30 each task needs (issue 28)."""

_SURVEYS: dict[str, reach.Survey] = {}


@pytest.fixture
def surveyed(make_env):
    """surveyed(task) -> `reach.survey` of the task over `reach.SEEDS`, measured once per session."""
    def _survey(task: str) -> reach.Survey:
        if task not in _SURVEYS:
            _SURVEYS[task] = reach.survey(make_env(task, render_backend="none", obs_mode="state_dict"))
        return _SURVEYS[task]
    return _survey


@pytest.mark.parametrize("task", ALL)
def test_every_demo_keyframe_lies_within_reach_of_the_shoulder(surveyed, task):
    s = surveyed(task)
    low, high = reach.REACH
    assert s.distances.shape == (len(reach.SEEDS), len(s.names))
    near, far = s.distances.min(), s.distances.max()
    assert low <= near and far <= high, f"{task}: keyframes {near:.3f}-{far:.3f} m from the shoulder"


@pytest.mark.parametrize("task", ALL)
def test_the_resting_robot_stands_clear_of_every_object(surveyed, task):
    assert surveyed(task).clearance >= reach.CLEARANCE


@pytest.mark.parametrize("task", ALL)
def test_the_workspace_starts_at_the_shoulder_and_holds_every_keyframe(surveyed, make_env, task):
    near, far = surveyed(task).bounds_ahead
    assert -0.10 <= near <= 0.02 and far - near == pytest.approx(1.0)  # RLBench 0.02..1.02, ARM -0.03..0.97
    u = make_env(task, render_backend="none", obs_mode="state_dict").unwrapped
    lo, hi = torch.tensor(u.SCENE_BOUNDS).view(2, 3) + torch.tensor(u.grid.centre)
    for seed in range(3):
        u.reset(seed=seed)
        for kf in u.demo_keyframes():
            assert ((kf.pose[0, :3] >= lo) & (kf.pose[0, :3] <= hi)).all(), (seed, kf.name)


@pytest.mark.parametrize("task", ALL)
def test_the_rest_pose_holds_the_hand_where_rest_qpos_does_from_maniskills_base(make_env, task):
    u = make_env(task, render_backend="none", obs_mode="state_dict").unwrapped
    u.reset(seed=0)

    def tool_at(base_x: float, qpos) -> Pose:
        u.agent.robot.set_pose(Pose.create_from_pq(torch.tensor([[base_x, 0.0, 0.0]])))
        u.agent.robot.set_qpos(torch.tensor(qpos)[None])
        return u.agent.tcp.pose

    reference = tool_at(ActiveCameraEnv.ROBOT_BASE[0], ActiveCameraEnv.REST_QPOS)
    rest = tool_at(u.robot_base[0], u.rest_qpos)
    assert float((rest.p - reference.p).norm()) < 1e-3 and float(rotation_error(rest.q, reference.q)[0]) < 1e-3
    assert u.rest_qpos[0] == pytest.approx(ActiveCameraEnv.REST_QPOS[0] + u.REST_TURN)
    u.reset(seed=0)


def test_rest_qpos_keeps_the_reference_without_a_move_and_refuses_an_unreachable_hand():
    assert robot.rest_qpos(ActiveCameraEnv.REST_QPOS, 0.0) == pytest.approx(ActiveCameraEnv.REST_QPOS, abs=1e-6)
    with pytest.raises(RuntimeError, match="out of reach"):
        robot.rest_qpos(ActiveCameraEnv.REST_QPOS, -0.5)


def test_the_committed_demo_count_holds_every_task_at_28_of_30_or_more():
    rows = pd.read_csv(DEMO_SUCCESS).set_index("task")
    assert sorted(rows.index) == ALL
    assert (rows.episodes == 30).all() and (rows.successes >= MIN_DEMOS).all(), rows[["successes"]]
    assert not rows.code_version.isna().any()

