"""Time the vision hot paths on one synthetic 128x128 view, 1 CPU thread, against their budgets.

Run: python3 benchmarks/bench_vision.py [--calls 50] [--threads 1]
The view is the OTA camera (fx = 110.85 px, 128x128) at r = 1.2 m, elevation 40 deg, azimuth 0,
looking at the origin; depth is the table plane z = 0 (pixels that miss it are invalid).
Budgets: voxelize 5 ms (the brief's target); ray_occupancy at stride 2, 64 samples 500 ms.
Also timed: the released resolution (stride 1, 128 samples) over the whole grid, and only for
the ROI cube (view_roi_entropy, what VOR / ASSIG / AIIG measure).
"""
from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable

import torch

from ota_skill.vision import OccupancyConfig, depth_to_points, ray_occupancy, view_roi_entropy, voxelize

IMG = 128
ROI = torch.tensor([[0.1, 0.0, 0.1]])
"""Centre of the timed ROI cube (m): on the table in view."""
FOCAL = 110.85
RADIUS = 1.2
ELEVATION = math.radians(40.0)
SCENE_BOUNDS = torch.tensor([-0.5, -0.5, -0.15, 0.5, 0.5, 0.85])
VOXELIZE_BUDGET_MS = 5.0
OCCUPANCY_BUDGET_MS = 500.0


def synthetic_view() -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Depth (1,H,W,1) int16 mm, rgb (1,H,W,3), intrinsic_cv (1,3,3), extrinsic_cv (1,3,4) of a table view."""
    eye = torch.tensor([RADIUS * math.cos(ELEVATION), 0.0, RADIUS * math.sin(ELEVATION)])
    forward = -eye / eye.norm()
    right = torch.linalg.cross(forward, torch.tensor([0.0, 0.0, 1.0]))
    right = right / right.norm()
    down = torch.linalg.cross(forward, right)
    cam2world = torch.stack([right, down, forward], dim=1)
    k = torch.tensor([[FOCAL, 0.0, IMG / 2], [0.0, FOCAL, IMG / 2], [0.0, 0.0, 1.0]])
    v, u = torch.meshgrid(torch.arange(IMG) + 0.5, torch.arange(IMG) + 0.5, indexing="ij")
    rays = torch.stack([(u - IMG / 2) / FOCAL, (v - IMG / 2) / FOCAL, torch.ones_like(u)], -1) @ cam2world.T
    z = -eye[2] / rays[..., 2]  # camera depth at which each ray meets the plane z = 0
    depth = torch.where(z > 0, z * 1000, torch.zeros_like(z)).round().to(torch.int16)[None, ..., None]
    ext = torch.cat([cam2world.T, (-cam2world.T @ eye)[:, None]], 1)[None]
    rgb = torch.randint(0, 256, (1, IMG, IMG, 3), dtype=torch.uint8)
    return depth, rgb, k[None], ext


def ms_per_call(fn: Callable[[], object], calls: int) -> float:
    """Mean wall time (ms) of fn over `calls` calls after 3 warm-up calls."""
    for _ in range(3):
        fn()
    start = time.perf_counter()
    for _ in range(calls):
        fn()
    return (time.perf_counter() - start) / calls * 1000


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=50, help="timed calls per measurement")
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    depth, rgb, k, ext = synthetic_view()
    points, valid = depth_to_points(depth, k, ext)
    colours = rgb.reshape(1, -1, 3)
    fast, default = OccupancyConfig(stride=2, samples=64), OccupancyConfig()
    rows = [
        ("depth_to_points", lambda: depth_to_points(depth, k, ext), None),
        ("voxelize 16^3", lambda: voxelize(points, colours, valid, SCENE_BOUNDS), VOXELIZE_BUDGET_MS),
        ("ray_occupancy stride 2, 64 samples", lambda: ray_occupancy(depth, k, ext, SCENE_BOUNDS, fast),
         OCCUPANCY_BUDGET_MS),
        ("ray_occupancy stride 1, 128 samples", lambda: ray_occupancy(depth, k, ext, SCENE_BOUNDS, default), None),
        ("view_roi_entropy 0.25 m ROI, 1/128", lambda: view_roi_entropy(depth, k, ext, SCENE_BOUNDS, ROI, default),
         None),
    ]
    print(f"{IMG}x{IMG} view, {int(valid.sum())} valid pixels, {args.threads} thread(s), {args.calls} calls each")
    for name, fn, budget in rows:
        ms = ms_per_call(fn, args.calls)
        ratio = f"   {ms / budget:.3f} x budget ({budget:g} ms)" if budget else ""
        print(f"{name:<38} {ms:9.2f} ms/call{ratio}")


if __name__ == "__main__":
    main()
