"""Env speed on this machine, each next to a yardstick measured in the same run.

Yardstick: one step of ManiSkill's own ``PickCube-v1`` with a 128x128 ``rgb+depth`` camera
(the cost of one physics control step plus one render). Printed: env creation, one observe
step (camera move + render of the active camera), one act step (IK, a joint path of many
control steps, one render), voxelisation of one 128x128 view, and env creation again after every env was
closed and freed (`tasks.make` keeps the render context, so a trainer's env and then an evaluation's do not
each start the renderer). Targets (issue 2): observe
step within 1.5x of the yardstick step; voxelisation under 5 ms.

    python benchmarks/bench_env.py [--task open_drawer] [--repeats 20]
"""

from __future__ import annotations

import argparse
import gc
import math
import statistics
import time

import gymnasium as gym
import mani_skill.envs  # noqa: F401  (registers PickCube-v1)
import torch

import ota_skill.tasks as tasks
from ota_skill.vision import obs_point_cloud, voxelize


def timed(fn, repeats: int) -> float:
    """Median wall time of fn() over repeats calls (s)."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", default="open_drawer")
    p.add_argument("--repeats", type=int, default=20)
    args = p.parse_args()
    torch.set_num_threads(1)

    t0 = time.perf_counter()
    yard = gym.make("PickCube-v1", obs_mode="rgb+depth", render_backend="cpu",
                    sensor_configs=dict(width=128, height=128))
    yard_make = time.perf_counter() - t0
    yard.reset(seed=0)
    yard_step = timed(lambda: yard.step(yard.action_space.sample() * 0), args.repeats)

    t0 = time.perf_counter()
    env = tasks.make(args.task, render_backend="cpu")
    make = time.perf_counter() - t0
    obs, _ = env.reset(seed=0)
    base = env.unwrapped
    views = iter(torch.deg2rad(torch.tensor([[35.0 + 10 * (k % 3), -120.0 + 12 * k]])) for k in range(10 ** 6))

    def observe():
        base.phase = 0
        env.step({"view": next(views)})

    observe_step = timed(observe, args.repeats)

    tcp0 = base.agent.tcp.pose.raw_pose.clone()
    offsets = iter([0.05 * math.sin(k) for k in range(10 ** 6)])

    def act():
        base.phase = 1
        target = tcp0.clone()
        target[:, 2] += 0.05 + next(offsets)
        env.step({"pose": torch.cat([target, torch.ones(1, 1)], -1)})

    act_step = timed(act, max(3, args.repeats // 4))

    obs = base.get_obs()
    points, rgb, valid = obs_point_cloud(obs, ["active"])
    bounds = torch.tensor(base.SCENE_BOUNDS)
    voxel = timed(lambda: voxelize(points, rgb, valid, bounds, 16), 50)

    rows = [
        ("env creation (s)", make, yard_make, "PickCube-v1 creation (first in process: renderer start-up)"),
        ("observe step (s)", observe_step, yard_step, "PickCube-v1 rgb+depth step; target <= 1.5x"),
        ("act step (s)", act_step, yard_step, "PickCube-v1 rgb+depth step"),
        ("voxelise one view (s)", voxel, yard_step, "PickCube-v1 step; target < 0.005 s absolute"),
    ]
    print(f"{'measure':26s} {'ours':>10s} {'yardstick':>10s} {'ratio':>7s}  yardstick")
    for name, ours, ref, what in rows:
        print(f"{name:26s} {ours:10.4f} {ref:10.4f} {ours / ref:7.2f}  {what}")
    env.close()
    yard.close()
    env = yard = base = obs = None  # the timed closures hold them: let them go
    gc.collect()
    t0 = time.perf_counter()
    tasks.make(args.task, render_backend="cpu").close()
    remake = time.perf_counter() - t0
    print(f"{'env creation, all freed':26s} {remake:10.4f} {yard_make:10.4f} {remake / yard_make:7.2f}  "
          "PickCube-v1 creation (cold); `tasks.make` holds the render context, so this stays warm")


if __name__ == "__main__":
    main()
