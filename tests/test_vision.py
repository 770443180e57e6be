"""Known-answer tests of ota_skill.vision on tiny synthetic inputs (no simulator)."""
import math

import pytest
import torch

from ota_skill.vision import (
    ROI_SIZE,
    OccupancyConfig,
    align_points,
    align_pose,
    binary_entropy,
    crop_bounds,
    depth_to_points,
    flatten_rgb,
    information_gain,
    obs_point_cloud,
    occupancy_probability,
    point_to_voxel_index,
    ray_occupancy,
    roi_entropy,
    roi_mask,
    unalign_points,
    unalign_pose,
    view_roi_entropy,
    voxel_centre,
    voxelize,
    wrap_angle,
)
from ota_skill.vision.voxels import VOXEL_SIZE, aligned_voxelize, expand_bounds, grid_index, in_bounds

# ---------------------------------------------------------------------------------------------
# Synthetic camera: 32x32 pixels at (0, 0, CAM_HEIGHT) looking straight down (world -z).
# OpenCV camera axes in the world: x_cam = +x, y_cam = -y, z_cam = -z.
# ---------------------------------------------------------------------------------------------
IMG = 32
FOCAL = 32.0
CAM_HEIGHT = 1.0
SCENE = torch.tensor([-0.5, -0.5, -0.5, 0.5, 0.5, 0.5])


def down_camera(n: int = 1) -> tuple[torch.Tensor, torch.Tensor]:
    """Intrinsics (n, 3, 3) and world->camera extrinsics (n, 3, 4) of the downward camera."""
    k = torch.tensor([[FOCAL, 0.0, IMG / 2], [0.0, FOCAL, IMG / 2], [0.0, 0.0, 1.0]])
    rot = torch.diag(torch.tensor([1.0, -1.0, -1.0]))
    trans = -rot @ torch.tensor([0.0, 0.0, CAM_HEIGHT])
    ext = torch.cat([rot, trans[:, None]], dim=1)
    return k.expand(n, 3, 3).clone(), ext.expand(n, 3, 4).clone()


def flat_depth(mm: int, n: int = 1) -> torch.Tensor:
    """Constant int16 depth image (n, IMG, IMG, 1) in millimetres."""
    return torch.full((n, IMG, IMG, 1), mm, dtype=torch.int16)


def quat_to_matrix(q: torch.Tensor) -> torch.Tensor:
    """Rotation matrices (N, 3, 3) of unit wxyz quaternions (N, 4)."""
    w, x, y, z = q.unbind(-1)
    return torch.stack(
        [
            torch.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            torch.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            torch.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


# ------------------------------------------------------------------------------- pointcloud --
def test_flat_plane_back_projects_to_known_height_and_footprint():
    k, ext = down_camera(2)
    depth = flat_depth(700, 2)
    depth[1, 0, 0, 0] = 0
    points, valid = depth_to_points(depth, k, ext)
    assert points.shape == (2, IMG * IMG, 3) and points.dtype == torch.float32
    assert valid.shape == (2, IMG * IMG) and valid[0].all() and not valid[1, 0] and valid[1, 1:].all()
    torch.testing.assert_close(points[valid][:, 2], torch.full((int(valid.sum()),), 0.3))
    # pixel (u=20, v=5): x = (20.5 - 16) * 0.7 / 32, y_cam = (5.5 - 16) * 0.7 / 32 and world y = -y_cam.
    p = points[0, 5 * IMG + 20]
    torch.testing.assert_close(p, torch.tensor([4.5 * 0.7 / 32, 10.5 * 0.7 / 32, 0.3]))


def test_back_projection_inverts_projection_for_a_tilted_camera():
    torch.manual_seed(0)
    k = torch.tensor([[[110.85, 0.0, 64.0], [0.0, 110.85, 64.0], [0.0, 0.0, 1.0]]])
    a, b = 0.7, -0.4
    rx = torch.tensor([[1.0, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    rz = torch.tensor([[math.cos(b), -math.sin(b), 0], [math.sin(b), math.cos(b), 0], [0, 0, 1.0]])
    rot = rx @ rz
    ext = torch.cat([rot, torch.tensor([[0.1], [-0.2], [1.3]])], 1)[None]
    depth = torch.randint(200, 3000, (1, 128, 128, 1), dtype=torch.int16)
    points, _ = depth_to_points(depth, k, ext)
    cam = points[0] @ rot.T + ext[0, :, 3]
    uv = cam[:, :2] / cam[:, 2:] * k[0, 0, 0] + k[0, :2, 2] - 0.5
    v, u = torch.meshgrid(torch.arange(128.0), torch.arange(128.0), indexing="ij")
    torch.testing.assert_close(uv, torch.stack([u.reshape(-1), v.reshape(-1)], -1), atol=1e-3, rtol=0)
    torch.testing.assert_close(cam[:, 2], depth.reshape(-1).float() / 1000, atol=1e-5, rtol=0)


def test_obs_point_cloud_concatenates_cameras_in_order():
    k, ext = down_camera(1)
    rgb = torch.randint(0, 256, (1, IMG, IMG, 3), dtype=torch.uint8)
    obs = {
        "sensor_data": {"a": {"depth": flat_depth(500), "rgb": rgb}, "b": {"depth": flat_depth(0), "rgb": rgb}},
        "sensor_param": {c: {"intrinsic_cv": k, "extrinsic_cv": ext} for c in "ab"},
    }
    points, colours, valid = obs_point_cloud(obs, ["a", "b"])
    assert points.shape == (1, 2 * IMG * IMG, 3) and colours.dtype == torch.uint8
    assert valid[:, : IMG * IMG].all() and not valid[:, IMG * IMG :].any()
    torch.testing.assert_close(colours[:, : IMG * IMG], flatten_rgb(rgb))
    with pytest.raises(AssertionError, match="not in"):
        obs_point_cloud(obs, ["c"])


# ----------------------------------------------------------------------------------- voxels --
def test_voxelize_known_means_index_and_occupancy():
    bounds = torch.tensor([0.0, 0.0, 0.0, 1.0, 1.0, 1.0])  # size 4 -> 0.25 m voxels
    points = torch.tensor(
        [
            [[0.10, 0.10, 0.10], [0.20, 0.05, 0.15], [0.60, 0.30, 0.90]]
            + [[1.00, 0.5, 0.5], [-0.1, 0.5, 0.5], [0.9, 0.9, 0.9]],
            [[0.90, 0.90, 0.90], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
        ]
    )
    rgb = torch.zeros(2, 6, 3, dtype=torch.uint8)
    rgb[0, 0] = torch.tensor([255, 0, 0])
    rgb[0, 1] = torch.tensor([0, 0, 255])
    rgb[0, 2] = 255
    valid = torch.tensor([[True, True, True, True, True, False], [True, False, False, False, False, False]])
    grid = voxelize(points, rgb, valid, bounds, size=4)
    assert grid.shape == (2, 10, 4, 4, 4)
    occ = grid[:, 9]
    # env 0: two points in voxel (0,0,0), one in (2,1,3); the x = 1.0 (max), x < 0 and invalid points drop.
    assert occ[0].sum() == 2 and occ[0, 0, 0, 0] == 1 and occ[0, 2, 1, 3] == 1
    torch.testing.assert_close(grid[0, :3, 0, 0, 0], torch.tensor([0.15, 0.075, 0.125]))
    torch.testing.assert_close(grid[0, 3:6, 0, 0, 0], torch.tensor([0.0, -1.0, 0.0]))
    torch.testing.assert_close(grid[0, :6, 2, 1, 3], torch.tensor([0.6, 0.3, 0.9, 1.0, 1.0, 1.0]))
    torch.testing.assert_close(grid[0, 6:9, 2, 1, 3], torch.tensor([0.5, 0.25, 0.75]))
    # empty voxel: zero means, index still filled
    torch.testing.assert_close(grid[0, :6, 3, 3, 3], torch.zeros(6))
    torch.testing.assert_close(grid[0, 6:9, 3, 3, 3], torch.tensor([0.75, 0.75, 0.75]))
    # env 1 is independent of env 0
    assert occ[1].sum() == 1 and occ[1, 3, 3, 3] == 1
    torch.testing.assert_close(grid[1, 3:6, 3, 3, 3], torch.full((3,), -1.0))


def test_voxelize_drops_everything_outside_and_ignores_nan_when_invalid():
    points = torch.tensor([[[2.0, 0.0, 0.0], [0.0, -0.6, 0.0], [0.0, 0.0, 0.5], [float("nan"), 0.0, 0.0]]])
    valid = torch.tensor([[True, True, True, False]])
    grid = voxelize(points, torch.zeros(1, 4, 3), valid, SCENE)
    assert grid[:, 9].sum() == 0 and torch.isfinite(grid).all()


def _dense_voxelize(points, rgb, valid, bounds, size=VOXEL_SIZE):
    """Every point indexed and summed, the outside and invalid ones as zeros: the plain algorithm `voxelize`
    must equal bit for bit."""
    n, p, _ = points.shape
    b = expand_bounds(bounds, n)
    keep = valid & in_bounds(points, b)
    index = point_to_voxel_index(points, b, size)
    flat = ((torch.arange(n)[:, None] * size + index[..., 0]) * size + index[..., 1]) * size + index[..., 2]
    values = torch.cat([points, rgb.float() / 127.5 - 1.0, torch.ones_like(points[..., :1])], -1)
    values = torch.where(keep[..., None], values, torch.zeros_like(values))
    sums = torch.zeros(n * size**3, 7).index_add_(0, flat.reshape(-1), values.reshape(-1, 7)).reshape(n, size, size,
                                                                                                  size, 7)
    means = sums[..., :6] / sums[..., 6:].clamp(min=1.0)
    grid = torch.cat([means, (grid_index(size).float() / size).expand(n, -1, -1, -1, -1), (sums[..., 6:] > 0).float()],
                     -1)
    return grid.permute(0, 4, 1, 2, 3).contiguous()


@pytest.mark.parametrize("crop", [True, False])
def test_voxelize_and_aligned_voxelize_equal_every_point_summed(crop: bool):
    g = torch.Generator().manual_seed(3)
    n, p = 6, 4000
    points = torch.rand(n, p, 3, generator=g) * 1.2 - 0.1
    points[:, ::97] = float("nan")
    rgb = torch.randint(0, 256, (n, p, 3), generator=g, dtype=torch.uint8)
    valid = torch.rand(n, p, generator=g) > 0.1
    centre, phi = torch.tensor([0.5, 0.0, 0.3]).expand(n, 3), (torch.rand(n, generator=g) - 0.5) * 4
    c = torch.rand(n, 3, generator=g) * 0.6 + 0.2
    bounds = crop_bounds(c) if crop else torch.tensor([0.0, -0.5, 0.0, 1.0, 0.5, 1.0])
    assert torch.equal(voxelize(points, rgb, valid, bounds), _dense_voxelize(points, rgb, valid, bounds))
    aligned = aligned_voxelize(points, rgb, valid, bounds, centre, phi)
    assert torch.equal(aligned, _dense_voxelize(align_points(points, centre, phi), rgb, valid, bounds))
    assert aligned[:, 9].sum() > 0


def test_voxel_index_centre_and_crop():
    bounds = torch.tensor([[0.0, 0.0, 0.0, 1.6, 1.6, 1.6]])  # size 16 -> 0.1 m voxels
    idx = point_to_voxel_index(torch.tensor([[[0.05, 0.15, 1.59], [-3.0, 0.0, 9.0]]]), bounds, 16)
    assert idx.dtype == torch.int64 and idx.tolist() == [[[0, 1, 15], [0, 0, 15]]]
    centre = voxel_centre(bounds, torch.tensor([[3, 0, 15]]), 16)
    torch.testing.assert_close(centre, torch.tensor([[0.35, 0.05, 1.55]]))
    crop = crop_bounds(centre)
    torch.testing.assert_close(crop, torch.tensor([[0.20, -0.10, 1.40, 0.50, 0.20, 1.70]]))


# -------------------------------------------------------------------------------- alignment --
def test_wrap_angle():
    a = torch.tensor([0.0, math.pi, -math.pi, 3 * math.pi / 2, -5 * math.pi / 2])
    torch.testing.assert_close(wrap_angle(a), torch.tensor([0.0, -math.pi, -math.pi, -math.pi / 2, -math.pi / 2]))


def test_point_at_camera_azimuth_maps_to_azimuth_zero():
    phi = torch.tensor([0.3, -2.0, 2.3])
    centre = torch.tensor([[0.1, -0.2, 0.0], [0.0, 0.0, 0.0], [-0.3, 0.4, 0.5]])
    r, z = 1.2, 0.7
    cam = centre + torch.stack([r * torch.cos(phi), r * torch.sin(phi), torch.full_like(phi, z)], -1)
    aligned = align_points(cam, centre, phi) - centre
    torch.testing.assert_close(aligned, torch.tensor([[r, 0.0, z]] * 3), atol=1e-6, rtol=0)


def test_align_points_round_trip_and_batch_shapes():
    torch.manual_seed(0)
    points, centre, phi = torch.randn(4, 100, 3), torch.randn(4, 3), torch.rand(4) * 6 - 3
    aligned = align_points(points, centre, phi)
    assert aligned.shape == points.shape
    torch.testing.assert_close(unalign_points(aligned, centre, phi), points, atol=1e-6, rtol=0)
    # distances to the centre's vertical axis and heights are preserved
    torch.testing.assert_close(aligned[..., 2], points[..., 2])
    radial = (points[..., :2] - centre[:, None, :2]).norm(dim=-1)
    torch.testing.assert_close((aligned[..., :2] - centre[:, None, :2]).norm(dim=-1), radial)


def test_align_pose_round_trip_and_rotation():
    torch.manual_seed(1)
    pos, centre, phi = torch.randn(5, 3), torch.randn(5, 3), torch.rand(5) * 6 - 3
    quat = torch.nn.functional.normalize(torch.randn(5, 4), dim=-1)
    apos, aquat = align_pose(pos, quat, centre, phi)
    torch.testing.assert_close(apos, align_points(pos, centre, phi))
    c, s = torch.cos(-phi), torch.sin(-phi)
    rz = torch.zeros(5, 3, 3)
    rz[:, 0, 0], rz[:, 0, 1], rz[:, 1, 0], rz[:, 1, 1], rz[:, 2, 2] = c, -s, s, c, 1.0
    torch.testing.assert_close(quat_to_matrix(aquat), rz @ quat_to_matrix(quat), atol=1e-6, rtol=0)
    bpos, bquat = unalign_pose(apos, aquat, centre, phi)
    torch.testing.assert_close(bpos, pos, atol=1e-6, rtol=0)
    torch.testing.assert_close(bquat, quat, atol=1e-6, rtol=0)


# -------------------------------------------------------------------------------- occupancy --
def test_binary_entropy_in_bits():
    p = torch.tensor([0.5, 0.0, 1.0, 0.12])
    torch.testing.assert_close(
        binary_entropy(p), torch.tensor([1.0, 0.0, 0.0, -(0.12 * math.log2(0.12) + 0.88 * math.log2(0.88))])
    )


def test_roi_entropy_unknown_free_occupied():
    centre = torch.zeros(3, 3)
    logodds = torch.stack([torch.zeros(10, 10, 10), torch.full((10, 10, 10), -20.0), torch.full((10, 10, 10), 20.0)])
    h = roi_entropy(logodds, SCENE, centre)
    torch.testing.assert_close(h[0], torch.tensor(1.0))
    assert h[1] < 1e-6 and h[2] < 1e-6


def test_roi_mask_selects_voxels_whose_centres_are_in_the_cube():
    bounds = torch.tensor([0.0, 0.0, 0.0, 1.0, 1.0, 1.0])  # 10 voxels -> centres 0.05 + 0.1 k
    mask = roi_mask(bounds, torch.tensor([[0.55, 0.55, 0.55], [0.0, 0.0, 0.0]]), 10, roi_size=0.25)
    expected = torch.zeros(2, 10, 10, 10, dtype=torch.bool)
    expected[0, 4:7, 4:7, 4:7] = True  # centres 0.45, 0.55, 0.65 lie within 0.55 +- 0.125
    expected[1, :1, :1, :1] = True  # only 0.05 lies within 0 +- 0.125
    assert torch.equal(mask, expected)


def test_ray_occupancy_flat_wall_free_in_front_occupied_at_unknown_behind():
    # Wall at z = 0.01 (depth 0.99 m), inside the 2 cm voxel layer z in [0, 0.02) (index 25).
    # Samples at depths 0.99 (k+1)/128 lie on horizontal planes: only the two hit samples land in
    # that layer; the third-last (z = 0.0255) is in the layer above.
    k, ext = down_camera(2)
    depth = flat_depth(990, 2)
    depth[1] = 0  # env 1 sees nothing: every ray is free out to `far`
    cfg = OccupancyConfig()
    grid = ray_occupancy(depth, k, ext, SCENE, cfg)
    assert grid.shape == (2, 50, 50, 50)
    column = grid[0, 24:26, 24:26]  # the voxels straight below the camera
    # one ray per voxel of the column here (pixel footprint 3.1 cm > 2 cm), so two hit samples each
    torch.testing.assert_close(column[..., 25], torch.full((2, 2), 2 * cfg.l_hit))
    assert (occupancy_probability(column[..., 25]) > 0.9).all()
    assert (column[..., 26:] < 0).all()
    assert (column[..., :25] == 0).all()
    assert (grid[0, :, :, :25] == 0).all()  # nothing behind the wall is observed
    assert (grid[1] <= 0).all() and (grid[1] < 0).any()
    # with far = 1.5 m the samples (1.2 cm apart) leave no gap: the column is free down to z = 0
    # (further down the four central rays leave the 4 cm wide column)
    near_far = ray_occupancy(depth[1:], k[1:], ext[1:], SCENE, OccupancyConfig(far=1.5))
    assert (near_far[0, 24:26, 24:26, 25:] < 0).all()


def test_ray_occupancy_stride_and_information_gain_sign():
    k, ext = down_camera(1)
    depth = flat_depth(990)
    coarse = ray_occupancy(depth, k, ext, SCENE, OccupancyConfig(stride=2, samples=64))
    # stride 2 keeps pixel (16, 16), whose ray runs down voxel column (x, y) = (25, 24); with 64
    # samples (1.55 cm apart) the two hit samples (z = 0.01, 0.0255) straddle layers 25 and 26.
    column = coarse[0, 25, 24]
    assert coarse.shape == (1, 50, 50, 50) and (column[25:27] > 0).all() and (column[27:] < 0).all()
    assert (coarse[0, :, :, :25] == 0).all()
    roi = torch.tensor([[0.0, 0.0, 0.1]])
    before = roi_entropy(torch.zeros(1, 50, 50, 50), SCENE, roi)
    after = roi_entropy(ray_occupancy(depth, k, ext, SCENE), SCENE, roi)
    gain = information_gain(before, after)
    assert gain.shape == (1,) and gain[0] > 0
    assert information_gain(after, before)[0] < 0


def test_ray_occupancy_within_a_box_matches_the_full_grid_there():
    # A tilted camera over a step-shaped surface, so rays cross the box at many depths; per-env bounds.
    k, ext = down_camera(2)
    tilt = math.radians(20)
    rot = torch.tensor([[1.0, 0, 0], [0, math.cos(tilt), -math.sin(tilt)], [0, math.sin(tilt), math.cos(tilt)]])
    ext[1, :, :3] = rot @ ext[1, :, :3]
    depth = flat_depth(990, 2)
    depth[:, :, :12] = 700
    depth[1, 20:, 20:] = 0
    bounds = torch.stack([SCENE, SCENE + 0.01])
    cfg = OccupancyConfig()
    centre = torch.tensor([[0.05, -0.1, 0.1], [-0.2, 0.15, 0.2]])
    full = ray_occupancy(depth, k, ext, bounds, cfg)
    half = ROI_SIZE / 2 + 0.02
    part = ray_occupancy(depth, k, ext, bounds, cfg, within=torch.cat([centre - half, centre + half], -1))
    mask = roi_mask(bounds, centre, cfg.resolution)
    assert (full[mask] != 0).any() and torch.equal(full[mask], part[mask])
    assert (part[~mask] != 0).sum() < (full[~mask] != 0).sum()
    torch.testing.assert_close(view_roi_entropy(depth, k, ext, bounds, centre, cfg),
                               roi_entropy(full, bounds, centre))
