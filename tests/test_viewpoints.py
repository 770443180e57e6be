"""The hemisphere grid: sizes, index <-> angle round trips, validation, geometry."""

import math

import pytest
import torch

from ota_skill.sim.viewpoints import PAPER_GRID, RELEASED_GRID, ViewpointGrid


def test_paper_grid_is_11_by_55():
    assert (PAPER_GRID.num_theta, PAPER_GRID.num_phi) == (11, 55)
    assert PAPER_GRID.radius == 1.2


def test_released_grid_is_one_option_away():
    assert (RELEASED_GRID.radius, RELEASED_GRID.num_theta, RELEASED_GRID.num_phi) == (1.3, 5, 28)


def test_index_angle_round_trip():
    t = torch.arange(PAPER_GRID.num_theta).repeat_interleave(PAPER_GRID.num_phi)
    p = torch.arange(PAPER_GRID.num_phi).repeat(PAPER_GRID.num_theta)
    angles = PAPER_GRID.angles(t, p)
    idx = PAPER_GRID.indices(angles)
    assert torch.equal(idx[:, 0], t) and torch.equal(idx[:, 1], p)
    assert math.isclose(math.degrees(angles[:, 0].min()), 10.0, abs_tol=1e-4)
    assert math.isclose(math.degrees(angles[:, 1].max()), 135.0, abs_tol=1e-4)


def test_position_lies_on_the_sphere_and_spherical_inverts_it():
    angles = torch.deg2rad(torch.tensor([[10.0, -135.0], [60.0, 135.0], [35.0, 0.0]]))
    pos = PAPER_GRID.position(angles)
    assert torch.allclose(pos.norm(dim=-1), torch.full((3,), 1.2), atol=1e-5)
    assert torch.allclose(PAPER_GRID.spherical(pos), angles, atol=1e-5)
    assert pos[2, 0] > 0 and abs(pos[2, 1]) < 1e-6  # phi = 0 is the far (+x) end of the table


@pytest.mark.parametrize("bad", [[[0.0, 0.0]], [[math.radians(35), math.radians(170)]], [[float("nan"), 0.0]]])
def test_validate_rejects_out_of_range_and_nan(bad):
    with pytest.raises(ValueError):
        PAPER_GRID.validate(torch.tensor(bad))


def test_bad_grid_config_is_rejected():
    with pytest.raises(ValueError):
        ViewpointGrid(theta_deg=(60.0, 10.0))


def test_initial_viewpoint_is_mid_theta_and_phi_zero():
    theta, phi = PAPER_GRID.initial(1)[0]
    assert math.isclose(math.degrees(theta), 35.0, abs_tol=1e-4) and phi == 0
