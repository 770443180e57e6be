"""`FlatPolicy`: one 10-wide row per observation, split by phase and made to fit the task's contract."""

import math

import numpy as np
import pytest
import torch

from ota_skill.demos.export.features import STATE_NAMES, STATE_WIDTH, state_vector
from ota_skill.sim.actions import FLAT_ACTION
from ota_skill.submissions.adapter import FlatPolicy
from ota_skill.submissions.contract import Contract

TASK = "press_switch"


def observation(phase: float) -> dict:
    """An observation as a non-privileged policy gets it (`contract.visible`), batch 1."""
    return {"agent": {"qpos": torch.arange(9.0)[None], "qvel": torch.zeros(1, 9)},
            "extra": {"tcp_pose": torch.tensor([[0.1, 0.2, 0.3, 1.0, 0, 0, 0]]), "gripper_open": torch.ones(1),
                      "finger_qpos": torch.zeros(1, 2), "camera": torch.tensor([[0.5, -1.0]]),
                      "phase": torch.tensor([phase])},
            "sensor_data": {"active": {"rgb": torch.zeros(1, 128, 128, 3, dtype=torch.uint8),
                                       "depth": torch.zeros(1, 128, 128, 1, dtype=torch.int16)}},
            "sensor_param": {}}


class Fixed:
    """A model that answers one row, and keeps what it was given."""

    def __init__(self, row):
        self.row, self.seen, self.resets = torch.tensor([row], dtype=torch.float32), [], 0

    def __call__(self, state, picture):
        self.seen.append((state, picture))
        return self.row

    def reset(self):
        self.resets += 1


def named(**values) -> list[float]:
    """A flat action row from its named columns (others 0)."""
    return [values.get(name, 0.0) for name in FLAT_ACTION]


def test_the_state_vector_and_the_picture_reach_the_model():
    model = Fixed(named(x=0.1, z=0.3, qw=1.0, theta=0.5, phi=0.5))
    policy = FlatPolicy(model, TASK)
    policy.reset()
    policy.observe(observation(0.0))
    state, picture = model.seen[-1]
    assert model.resets == 1 and state.shape == (1, STATE_WIDTH) and picture.shape == (1, 128, 128, 3)
    assert state[0, STATE_NAMES.index("phase")] == 0 and state[0, STATE_NAMES.index("theta")] == 0.5
    assert torch.equal(state, state_vector(observation(0.0)))
    FlatPolicy(model, TASK, channels_first=True).act(observation(1.0))
    assert model.seen[-1][1].shape == (1, 3, 128, 128) and model.seen[-1][1].dtype == torch.float32


def test_rows_are_split_by_phase_and_made_valid():
    contract = Contract.of_task(TASK)
    row = named(x=5.0, y=-5.0, z=0.2, qw=2.0, qx=0.0, qy=0.0, qz=0.0, gripper_open=1.7, theta=2.0, phi=-9.0)
    policy = FlatPolicy(Fixed(row), TASK)
    view = policy.observe(observation(0.0))
    assert view.shape == (1, 2) and view.dtype == torch.float32
    assert torch.allclose(view, torch.tensor([[contract.view_high[0], contract.view_low[1]]]))
    pose = policy.act(observation(1.0))
    assert pose.shape == (1, 8)
    assert torch.allclose(pose[0, :3], torch.tensor([contract.workspace_high[0], contract.workspace_low[1], 0.2]))
    assert torch.allclose(pose[0, 3:7], torch.tensor([1.0, 0, 0, 0])) and pose[0, 7] == 1.0
    contract.check_view(view.numpy())  # what the evaluator checks, with no clipping
    contract.check_pose(pose.numpy())


def test_a_row_inside_the_contract_passes_unchanged():
    row = named(x=0.05, y=-0.1, z=0.2, qw=0.5, qx=0.5, qy=-0.5, qz=0.5, gripper_open=0.0, theta=math.radians(30),
                phi=math.radians(45))
    policy = FlatPolicy(Fixed(row), TASK)
    assert np.allclose(policy.act(observation(1.0))[0].numpy(), row[:8])
    assert np.allclose(policy.observe(observation(0.0))[0].numpy(), row[8:])


@pytest.mark.parametrize("answer, message", [
    (torch.full((1, 10), float("nan")), "NaN"),
    (torch.zeros(1, 8), r"shape \(1, 8\)"),
    (torch.zeros(1, 10), "quaternion of norm 0"),
])
def test_a_model_answer_that_cannot_be_made_valid_is_an_error_that_says_why(answer, message):
    policy = FlatPolicy(lambda state, picture: answer, TASK)
    with pytest.raises(ValueError, match=message):
        policy.act(observation(1.0))
