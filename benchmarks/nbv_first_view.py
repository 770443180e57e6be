"""Does the NBV learn the demos' first view when it learns nothing else? Its viewpoint head on the raw keyframe rows.

Run: python3 benchmarks/nbv_first_view.py --task take_money_out_safe [--updates 400] [--seed 0] [--time-input]
     python3 benchmarks/nbv_first_view.py --run runs/standard/take_money_out_safe/ours/seed0 [--updates 250]
Builds Ours' NBV rows of the raw demo keyframe transitions (no augmentation: one row per waypoint, the first one
the move from the reset view) of training demos 0-29 and held-out demos 30-39, at `standard`'s resolved config.
Then either trains a fresh NBV network on the training rows alone, with the cross-entropy of the recipe's supervised
term (voxel and viewpoint bins, batch 8, the NBV's learning rate, gradients clipped as in training), and scores it
every quarter of `--updates`; or (`--run`) scores a trained run's NBV on the same rows. The score: the azimuth (phi)
bin against the demo's, on the first rows (the view the closed loop takes before its first act) and the later ones:
within one bin (5 deg), within three, and the mean distance in bins. `--time-input` appends the episode's progress
to the proprio, as ARM's ``time_in_state`` does ((1 - t / 9) * 2 - 1 at keyframe t, 10 act steps): whether knowing
"this is the first step" is what the head lacks. This is the measurement behind docs/results.md's "The NBV's first
view" (the lever it rules out).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from ota_skill.agents import augment, losses
from ota_skill.agents.network import QAttentionNet
from ota_skill.agents.qattention import PROPRIO_DIM, VOXEL_CHANNELS
from ota_skill.agents.stack import Stack, load_policy
from ota_skill.protocol import MAX_STEPS
from ota_skill.training.config import resolve
from ota_skill.training.demo_replay import demo_episodes

PROPRIO_VIEW = slice(10, 12)
"""The current view's (normalised theta, phi) in the proprio vector (`agents.stack.proprio_of`)."""
TRAIN, HELDOUT = range(30), range(30, 40)
"""The demo seeds the rows come from: `standard`'s 30 training demos and its 10 held-out ones."""


def keyframe_rows(stack: Stack, task: str, seeds: range) -> dict[str, torch.Tensor]:
    """The NBV's rows of the raw keyframe transitions of demos `seeds`, with ``t``, each row's keyframe index."""
    out = []
    for ep in demo_episodes(task, seeds.stop)[seeds.start:]:
        plan = augment.plan_episode(ep, augment.AugmentConfig(enabled=False), np.random.default_rng(0))
        rows, _, _ = augment.demo_rows(stack, ep, plan, None)
        out.append(rows | {"t": torch.arange(len(rows["reward"]))})
    return {k: torch.cat([r[k] for r in out]) for k in out[0]}


def proprio(rows: dict, keys, time_input: bool, view_input: bool = True) -> torch.Tensor:
    """The rows' proprio, with the episode's progress appended (ARM's ``time_in_state``) if `time_input`, and its
    current-view entries zeroed without `view_input`."""
    p = rows[keys.proprio].float()
    if not view_input:
        p = p.clone()
        p[:, PROPRIO_VIEW] = 0.0
    if not time_input:
        return p
    return torch.cat([p, ((1 - rows["t"].float() / (MAX_STEPS - 1)) * 2 - 1)[:, None]], 1)


def score(net: QAttentionNet, rows: dict, layer, time_input: bool = False, view_input: bool = True) -> str:
    """The phi bin against the demo's on the first rows and the later ones (`layer`: the NBV's layer config)."""
    with torch.no_grad():
        _, heads = net(rows[layer.keys.voxels].float(), proprio(rows, layer.keys, time_input, view_input))
    bins = layer.head_bins[1]
    d = (losses.argmax_heads(heads, layer.head_bins)[:, 1] - rows[layer.keys.head_bins][:, 1]).abs()
    d = torch.minimum(d, bins - d).float()  # azimuth bins wrap around
    first = rows["t"] == 0
    return (f"first: within 1 {(d[first] <= 1).float().mean():.2f}, within 3 {(d[first] <= 3).float().mean():.2f}, "
            f"{d[first].mean():.1f} bins off; later: within 1 {(d[~first] <= 1).float().mean():.2f}")


def main() -> None:
    """Train the NBV alone on the keyframe rows (or score `--run`'s) and print the first view's fit."""
    p = argparse.ArgumentParser(description=main.__doc__)
    p.add_argument("--task", default="take_money_out_safe")
    p.add_argument("--run", help="score this trained run's NBV instead of training one")
    p.add_argument("--updates", type=int, help="updates of the fresh NBV (default 400); with --run, score the "
                   "checkpoint the run kept there (default its last)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--time-input", action="store_true", help="append the episode's progress to the proprio")
    p.add_argument("--no-view-input", action="store_true", help="zero the current view in the proprio")
    args = p.parse_args()
    if args.updates is not None and args.updates < (0 if args.run else 1):
        p.error("--updates must be >= 1 for a fresh NBV, >= 0 with --run")
    torch.set_num_threads(1)
    updates = 400 if args.updates is None else args.updates
    torch.manual_seed(args.seed)
    if args.run:
        policy = load_policy(args.run, updates=args.updates)
        stack, task = policy.stack, policy.meta["task"]
    else:
        stack, task = Stack(resolve("ours", "standard")), args.task
        stack.build(training=True)
    layer = stack.nbv.layer_config
    keys = layer.keys
    train, heldout = keyframe_rows(stack, task, TRAIN), keyframe_rows(stack, task, HELDOUT)
    if args.run:
        net = stack.nbv.layer.online
        print(f"{args.run} at {policy.meta['updates']} updates: train {score(net, train, layer)} | "
              f"held out {score(net, heldout, layer)}")
        return
    net = QAttentionNet(VOXEL_CHANNELS, PROPRIO_DIM + args.time_input, sum(layer.head_bins), layer.width,
                        layer.voxel_size, layer.dense_feats, layer.latent)
    optimizer = torch.optim.Adam(net.parameters(), lr=layer.lr)
    rng, n, start = torch.Generator().manual_seed(args.seed), len(train["reward"]), time.time()
    print(f"{task}, seed {args.seed}, time input {args.time_input}, view input {not args.no_view_input}: {n} training "
          "rows")
    for update in range(1, updates + 1):
        rows = torch.randint(0, n, (8,), generator=rng)
        batch = {k: v[rows] for k, v in train.items()}
        q_map, heads = net(batch[keys.voxels].float(), proprio(batch, keys, args.time_input, not args.no_view_input))
        loss = losses.cross_entropy(q_map, heads, batch[keys.voxel_index], batch[keys.head_bins], layer.head_bins)
        loss = loss.mean()
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_value_(net.parameters(), layer.grad_clip)
        optimizer.step()
        if update % max(1, updates // 4) == 0:
            print(f"{update:5d} updates ({time.time() - start:.0f} s): "
                  f"train {score(net, train, layer, args.time_input, not args.no_view_input)} | "
                  f"held out {score(net, heldout, layer, args.time_input, not args.no_view_input)}", flush=True)


if __name__ == "__main__":
    main()
