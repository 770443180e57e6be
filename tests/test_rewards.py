"""Known-answer tests of the task-agnostic auxiliary rewards r_i and r_e (paper Eq. 5-6)."""

from __future__ import annotations

import math

import pytest
import torch

from ota_skill.agents import rewards
from ota_skill.vision.occupancy import roi_entropy

BOUNDS = torch.tensor([-0.5, -0.5, -0.15, 0.5, 0.5, 0.85])
RES = 20
"""5 cm voxels over the 1 m scene in these tests."""


def test_interaction_reward_cases():
    roi = torch.zeros(5, 3)
    gripper = torch.tensor([[0.1, 0.0, 0.0], [0.1, 0.0, 0.0], [0.1, 0.0, 0.0], [0.3, 0.0, 0.0],
                            [rewards.REACH_RADIUS, 0.0, 0.0]])
    executed = torch.tensor([True, True, False, True, True])
    nonempty = torch.tensor([True, False, True, True, False])
    r = rewards.interaction_reward(executed, gripper, roi, nonempty)
    # reachable + non-empty, reachable + empty, execution failed, too far, on the radius (reachable, empty)
    assert r.tolist() == pytest.approx([0.02, 0.0, -0.02, -0.02, 0.0])


def test_interaction_reward_value_and_radius_are_parameters():
    r = rewards.interaction_reward(torch.tensor([True]), torch.tensor([[0.0, 0.0, 0.5]]), torch.zeros(1, 3),
                                   torch.tensor([True]), value=0.1, radius=0.6)
    assert r.tolist() == pytest.approx([0.1])


def test_demo_interaction_reward():
    assert rewards.demo_interaction_reward(torch.tensor([True, False])).tolist() == pytest.approx([0.02, 0.0])


def test_entropy_reward_is_k_times_entropy_drop_and_zero_when_undefined():
    before = torch.tensor([0.9, 0.2, math.nan, 0.5])
    after = torch.tensor([0.4, 0.6, 0.3, math.nan])
    assert rewards.entropy_reward(before, after).tolist() == pytest.approx([0.5, -0.4, 0.0, 0.0])
    assert rewards.entropy_reward(before[:1], after[:1], k=2.0).tolist() == pytest.approx([1.0])


def roi_grid(value_inside: float, roi=(0.0, 0.0, 0.35)) -> torch.Tensor:
    """A log-odds grid: 0 (p = 0.5) everywhere except `value_inside` on the voxels of the ROI cube."""
    grid = torch.zeros(1, RES, RES, RES)
    mask = rewards.roi_mask(BOUNDS, torch.tensor([roi]), RES)
    grid[mask] = value_inside
    return grid


def test_entropy_of_unknown_and_certain_roi():
    roi = torch.tensor([[0.0, 0.0, 0.35]])
    unknown = roi_entropy(roi_grid(0.0), BOUNDS, roi)
    certain = roi_entropy(roi_grid(20.0), BOUNDS, roi)
    assert unknown.item() == pytest.approx(1.0) and certain.item() == pytest.approx(0.0, abs=1e-6)
    # moving from an unknown view to one that sees the ROI: r_e = 1 bit
    assert rewards.entropy_reward(unknown, certain).item() == pytest.approx(1.0, abs=1e-6)


def test_roi_nonempty_needs_an_occupied_voxel_inside_the_cube():
    roi = torch.tensor([[0.0, 0.0, 0.35]])
    assert rewards.roi_nonempty(roi_grid(2.2), BOUNDS, roi).item()       # p = 0.90 > 0.7
    assert not rewards.roi_nonempty(roi_grid(0.5), BOUNDS, roi).item()   # p = 0.62
    far = torch.tensor([[0.4, 0.4, 0.0]])
    assert not rewards.roi_nonempty(roi_grid(2.2), BOUNDS, far).item()


def test_roi_statistics_match_the_direct_computation():
    gen = torch.Generator().manual_seed(0)
    logodds = torch.randn(3, RES, RES, RES, generator=gen) * 3
    roi = torch.rand(60, 3, generator=gen) * 1.6 - 0.8 + torch.tensor([0.0, 0.0, 0.35])
    grid = torch.randint(0, 3, (60,), generator=gen)
    stats = rewards.ROIStatistics(logodds, BOUNDS)
    fast, slow = stats.entropy_of(grid, roi), roi_entropy(logodds[grid], BOUNDS, roi)
    assert torch.equal(fast.isnan(), slow.isnan()) and fast.isnan().any() and (~fast.isnan()).any()
    torch.testing.assert_close(fast[~fast.isnan()], slow[~slow.isnan()], atol=1e-5, rtol=0)
    assert torch.equal(stats.nonempty(grid, roi), rewards.roi_nonempty(logodds[grid], BOUNDS, roi))
