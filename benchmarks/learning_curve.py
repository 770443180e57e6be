"""Held-out keyframe accuracy of a method's layers against updates, at the quick profile's scale.

Run: python3 benchmarks/learning_curve.py [--task press_switch] [--method ours] [--seed 0] [--updates 1000]
     [--every 250] [--episodes 10]
Trains with the `quick` settings (width 8, batch 8, 4x learning rates, its replay and demo sampling) but `--updates`
updates, and after every `--every` updates scores the greedy layers on the keyframe actions of
held-out demo seeds (`training.accuracy.keyframe_accuracy`, seeds 30-39 by default: the demos are 0-29; each score also
for the final waypoint and the others apart, `<layer>/final/...` and `<layer>/other/...`, so a curve shows
where value stops) and,
with `--episodes N`, runs N episodes of the benchmark's evaluation protocol (the env seeds of `--seed`):
success rate, episode length and the execution-failure / timeout shares.
Prints one JSON line per checkpoint and writes them to <run-dir>.curve.json; `train_cpu_s` is the process's CPU
seconds of training up to that checkpoint (setup and the update loop with its online episodes, every thread;
the checks themselves left out), the axis of a learning-per-CPU-second comparison. This is the
measurement behind docs/results.md's "what more updates buy"; on 2 CPU cores Ours on press_switch takes
0.3-0.45 s per update, both layers and the online episodes included (2000 updates with four
checks of 30 keyframes and 10 evaluation episodes each: 13.2 min). `--set FIELD=VALUE` overrides
further method-config fields (JSON values, taken as they are: a learning rate set here is not scaled)
for diagnostics; the run is then named after them.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import fields, replace
from pathlib import Path

import torch

from ota_skill.agents.methods import MethodConfig
from ota_skill.agents.stack import load_policy
from ota_skill.demos.storage import DEFAULT_ROOT
from ota_skill.evaluation import evaluator, metrics
from ota_skill.training.accuracy import keyframe_accuracy
from ota_skill.training.profiles import PROFILES
from ota_skill.training.trainer import train
from ota_skill.utils.files import atomic_write_text


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", default="press_switch")
    p.add_argument("--method", default="ours")
    p.add_argument("--seed", type=int, default=0, help="training seed (default 0; the evaluation seeds follow it)")
    p.add_argument("--updates", type=int, default=1000)
    p.add_argument("--every", type=int, default=250, help="updates between accuracy checks")
    p.add_argument("--heldout", default="30-39", metavar="A-B", help="demo seeds to score")
    p.add_argument("--run-dir", default="runs/learning_curve")
    p.add_argument("--demo-dir", default=str(DEFAULT_ROOT))
    p.add_argument("--episodes", type=int, default=0,
                   help="also run this many episodes of the evaluation protocol at every check (bench seeds)")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads (default 1, as a grid's Ray worker)")
    p.add_argument("--set", nargs="*", default=[], metavar="FIELD=VALUE",
                   help="further method-config overrides (JSON values), e.g. nbp_lr=0.002")
    args = p.parse_args()
    if args.updates < 1 or args.every < 1 or args.episodes < 0:
        p.error("--updates and --every must be positive, --episodes >= 0")
    lo, hi = (int(x) for x in args.heldout.split("-"))
    torch.set_num_threads(args.threads)
    known = {f.name for f in fields(MethodConfig)}
    if bad := [kv for kv in args.set if "=" not in kv or kv.split("=", 1)[0] not in known]:
        p.error(f"--set takes FIELD=VALUE with a MethodConfig field; got {bad}")
    sets = dict(kv.split("=", 1) for kv in args.set)
    try:
        values = {k: json.loads(v) for k, v in sets.items()}
    except json.JSONDecodeError as e:
        p.error(f"--set values must be JSON: {e}")
    quick = PROFILES["quick"]
    seed_tag = [f"seed{args.seed}"] if args.seed else []
    name = "-".join([f"quick-{args.updates}", *(f"{k}{v}" for k, v in sets.items()), *seed_tag])
    profile = replace(quick, name=name, overrides={**quick.overrides, "updates": args.updates, **values},
                      checkpoint_every=args.every)
    run_dir = Path(args.run_dir) / f"{args.task}__{args.method}__{name}"
    curve, began, scoring_cpu = [], time.time(), 0.0
    cpu0 = time.process_time()

    def score(event: str, counters: dict) -> None:
        nonlocal scoring_cpu
        if event != "checkpoint":
            return
        scored = time.process_time()
        policy = load_policy(run_dir)
        acc = keyframe_accuracy(policy, args.task, list(range(lo, hi + 1)), args.demo_dir)
        if args.episodes:
            summary = metrics.summarise(evaluator.evaluate(policy, args.task, args.seed, args.episodes))
            acc.update({f"eval/{k}": summary[k] for k in ("sr", "el", "ef", "to")})
        train_cpu = scored - cpu0 - scoring_cpu
        scoring_cpu += time.process_time() - scored
        curve.append({"updates": counters["updates"], "wall_s": round(time.time() - began, 1),
                      "train_cpu_s": round(train_cpu, 1), **acc})
        print(json.dumps(curve[-1]), flush=True)

    train(args.task, args.method, args.seed, profile, run_dir, demo_root=args.demo_dir, progress=False, callback=score)
    atomic_write_text(run_dir.parent / f"{run_dir.name}.curve.json", json.dumps(curve, indent=1))


if __name__ == "__main__":
    main()
