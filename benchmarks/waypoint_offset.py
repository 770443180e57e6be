"""How a trained policy's decision at one waypoint moves when the arm arrived a little off the demo's previous one.

Run: python3 benchmarks/waypoint_offset.py RUN_DIR [--task open_drawer] [--waypoint 2] [--seeds 0 1 2 3 4 5]
     [--offset 0.01] [--out benchmarks/results/waypoint_offset/<name>.csv]
On the scenes of training demos `--seeds` (the policy learnt from these very demos), the env executes the demo's
own actions of waypoints 0 .. k-1 (k = `--waypoint`), the last of them moved by 0 or +-`--offset` m along one
world axis, and then asks the policy (greedy, its own observe step first for active cameras) for waypoint k; and,
as in closed loop, after the policy's own actions of waypoints 0 .. k-1. Each row: how far its target and its
depth-0 ROI land from the demo's waypoint k (cm), and how far the tool was from where the demo's had been before
the decision (cm). A policy that fits its demos and generalises should be as right after a 1 cm offset as at none;
this is the measurement behind docs/results.md's "From fit to success".
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from ota_skill import tasks
from ota_skill.agents.augment import WAYPOINT_STAGE
from ota_skill.agents.stack import load_policy
from ota_skill.evaluation.evaluator import clip_pose
from ota_skill.training.demo_replay import demo_episodes
from ota_skill.utils.files import atomic_write_text

BACKEND = {} if torch.cuda.is_available() else {"render_backend": "cpu"}
"""The env's backend (CPU rendering without a GPU)."""


def decide(env, policy, obs: dict, pose: torch.Tensor | None) -> tuple[dict, torch.Tensor]:
    """One observe (active cameras) + act step: `pose` (1, 8), or the policy's own when None; -> next obs, pose."""
    base = env.unwrapped
    if base.observe_enabled:
        view = base.grid.clip(torch.as_tensor(policy.observe(obs), dtype=torch.float32).reshape(1, 2))
        obs, *_ = env.step({"view": view})
    if pose is None:
        pose = clip_pose(base, torch.as_tensor(policy.act(obs)).reshape(1, 8))
    obs, *_ = env.step({"pose": pose})
    return obs, pose


def probe(env, policy, seed: int, demo: list[torch.Tensor], tool: np.ndarray, waypoint: int,
          offset: torch.Tensor | None) -> dict:
    """Waypoint `waypoint`'s decision after the demo's actions (the last moved by `offset`), or after the policy's
    own (`offset` None)."""
    policy.reset()
    obs, _ = env.reset(seed=seed)
    for j in range(waypoint):
        action = None
        if offset is not None:
            action = demo[j].clone()
            if j == waypoint - 1:
                action[0, :3] += offset
        obs, _ = decide(env, policy, obs, action)
    before = obs["extra"]["tcp_pose"][0, :3].cpu().numpy()
    _, pose = decide(env, policy, obs, None)
    target = demo[waypoint][0, :3]
    return {"target_cm": 100 * float((pose[0, :3].cpu() - target).norm()),
            "roi_cm": 100 * float((policy.roi[0, :3].cpu() - target).norm()),
            "tool_off_cm": 100 * float(np.linalg.norm(before - tool))}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run_dir")
    p.add_argument("--task", default="open_drawer")
    p.add_argument("--waypoint", type=int, default=2, help="the waypoint decided (>= 1; open_drawer's 2: the pull)")
    p.add_argument("--seeds", type=int, nargs="*", default=list(range(6)), help="training demo seeds (scenes)")
    p.add_argument("--offset", type=float, default=0.01, help="move of the previous waypoint per axis (m)")
    p.add_argument("--out", default=None, help="CSV (default benchmarks/results/waypoint_offset/<run>.csv)")
    args = p.parse_args()
    if args.waypoint < 1 or args.offset <= 0:
        p.error("--waypoint must be >= 1 and --offset > 0")
    torch.set_num_threads(1)
    policy = load_policy(args.run_dir)
    if args.seeds and max(args.seeds) >= policy.stack.config.demos:
        p.error(f"--seeds must be training demo seeds (< {policy.stack.config.demos})")
    env = tasks.make(args.task, camera_set=policy.camera_set, **BACKEND)
    episodes = {ep.seed: ep for ep in demo_episodes(args.task, max(args.seeds) + 1)}
    offsets = {"none": torch.zeros(3)}
    for axis, name in enumerate("xyz"):
        for sign in (-1, 1):
            offsets[f"{'+-'[sign < 0]}{name}"] = sign * args.offset * torch.eye(3)[axis]
    rows = []
    try:
        for seed in args.seeds:
            if seed not in episodes:
                continue  # a failed demo has no actions to replay
            ep = episodes[seed]
            demo = [torch.as_tensor(a, dtype=torch.float32).reshape(1, 8) for a in ep.pose_actions]
            after = [f for f in ep.frames if f.keyframe and f.stage == WAYPOINT_STAGE]  # after each waypoint
            tool = after[args.waypoint - 1].tcp_pose[:3]
            for name, offset in [*offsets.items(), ("policy", None)]:
                rows.append({"seed": seed, "start": name,
                             **probe(env, policy, seed, demo, tool, args.waypoint, offset)})
                print(rows[-1], flush=True)
    finally:
        env.close()
    table = pd.DataFrame(rows).round(2)
    out = Path(args.out or f"benchmarks/results/waypoint_offset/{Path(args.run_dir).name}.csv")
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out, table.to_csv(index=False))
    summary = table.groupby("start", sort=False).agg(target_cm=("target_cm", "median"),
                                                     off_5cm=("target_cm", lambda x: (x > 5).mean()))
    print(summary.round(2).to_markdown())


if __name__ == "__main__":
    main()
