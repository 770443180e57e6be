"""How a method fits its demos and succeeds against updates, at the quick profile's scale.

Run: python3 benchmarks/learning_curve.py [--task press_switch] [--method ours] [--seed 0] [--updates 1000]
     [--every 250] [--episodes 10] [--execute] [--breakdown 10] [--recipe] [--set FIELD=VALUE ...]
Trains with quick's settings (`profiles.QUICK`: width 16, batch 8, 4x learning rates, its replay and demo sampling;
without the recipe unless `--recipe`) but `--updates` updates (1000: `standard`'s run), and after every `--every`
updates scores the greedy layers on the keyframe actions of its own training demos (seeds 0-29) and of `--heldout`
demos after them (`training.fit.fit_scores`: ``fit/train/...`` and ``fit/heldout/...``; with `--execute`, also
whether each held-out target would execute) and, with `--episodes N`, runs N episodes of the benchmark's evaluation
protocol (the env seeds of `--seed`): success rate, episode length and the execution-failure / timeout shares. With
`--breakdown N`, the final checkpoint also runs closed-loop on the scenes of training demos 0 .. N-1 and compares
every act step, there and in the final evaluation episodes, with the demo keyframe it was at
(`evaluation.waypoints.step_table`): written as <run-dir>.steps.csv (one row per step, `scenes` train or eval) and
printed per waypoint (`evaluation.waypoints.waypoint_table`).
Prints one JSON line per checkpoint and writes them to <run-dir>.curve.json; `train_cpu_s` is the process's CPU
seconds of training up to that checkpoint (setup and the update loop with its online episodes, every thread;
the checks themselves left out), the axis of a learning-per-CPU-second comparison. This is the
measurement behind docs/results.md's "what more updates buy"; on 2 CPU cores Ours on press_switch takes
0.3-0.45 s per update, both layers and the online episodes included (2000 updates with four
checks of 30 keyframes and 10 evaluation episodes each: 13.2 min). `--recipe` trains with `profiles.CPU_RECIPE`
(the run named `quick-<updates>-recipe-...`). `--set FIELD=VALUE` overrides
further method-config fields (JSON values, taken as they are: a learning rate set here is not scaled)
for diagnostics; the run is then named after them.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import fields, replace
from pathlib import Path

import pandas as pd
import torch

from ota_skill import tasks
from ota_skill.agents.methods import MethodConfig
from ota_skill.agents.stack import load_policy
from ota_skill.demos.storage import DEFAULT_ROOT
from ota_skill.evaluation import evaluator, metrics
from ota_skill.evaluation.waypoints import scene_keyframes, step_table, waypoint_table
from ota_skill.training.fit import HELDOUT, fit_scores
from ota_skill.training.profiles import CPU_RECIPE, PROFILES, QUICK
from ota_skill.training.trainer import train
from ota_skill.utils.files import atomic_write_text

BACKEND = {} if torch.cuda.is_available() else {"render_backend": "cpu"}
"""The evaluation env's backend."""


def _value(text: str):
    """A --set value: JSON (numbers, true / false), else the text itself (a name, e.g. ``lr_schedule=cosine``)."""
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def summary_of(records: list) -> dict[str, float]:
    """SR, EL, EF and TO of episode records (empty: none)."""
    if not records:
        return {}
    summary = metrics.summarise(records)
    return {k: summary[k] for k in ("sr", "el", "ef", "to")}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", default="press_switch")
    p.add_argument("--method", default="ours")
    p.add_argument("--seed", type=int, default=0, help="training seed (default 0; the evaluation seeds follow it)")
    p.add_argument("--updates", type=int, default=1000)
    p.add_argument("--every", type=int, default=250, help="updates between accuracy checks")
    p.add_argument("--heldout", type=int, default=HELDOUT,
                   help="held-out demos to score (the seeds after the training demos')")
    p.add_argument("--execute", action="store_true", help="also score whether held-out targets would execute (IK)")
    p.add_argument("--breakdown", type=int, default=0, metavar="N",
                   help="closed-loop on the scenes of training demos 0..N-1 at the end, per waypoint")
    p.add_argument("--run-dir", default="runs/learning_curve")
    p.add_argument("--demo-dir", default=str(DEFAULT_ROOT))
    p.add_argument("--episodes", type=int, default=0,
                   help="also run this many episodes of the evaluation protocol at every check (bench seeds)")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads (default 1, as a grid's Ray worker)")
    p.add_argument("--recipe", action="store_true",
                   help="train with the CPU recipe (`profiles.CPU_RECIPE`; --set overrides it)")
    p.add_argument("--set", nargs="*", default=[], metavar="FIELD=VALUE",
                   help="further method-config overrides (JSON values, or a bare name), e.g. nbp_lr=0.002")
    args = p.parse_args()
    if args.updates < 1 or args.every < 1 or min(args.episodes, args.heldout, args.breakdown) < 0:
        p.error("--updates and --every must be positive, --episodes, --heldout and --breakdown >= 0")
    torch.set_num_threads(args.threads)
    known = {f.name for f in fields(MethodConfig)}
    if bad := [kv for kv in args.set if "=" not in kv or kv.split("=", 1)[0] not in known]:
        p.error(f"--set takes FIELD=VALUE with a MethodConfig field; got {bad}")
    sets = dict(kv.split("=", 1) for kv in args.set)
    values = {**(CPU_RECIPE if args.recipe else {}), **{k: _value(v) for k, v in sets.items()}}
    quick = PROFILES["quick"]
    seed_tag = [f"seed{args.seed}"] if args.seed else []
    name = "-".join([f"quick-{args.updates}", *(["recipe"] if args.recipe else []),
                     *(f"{k}{v}" for k, v in sets.items()), *seed_tag])
    profile = replace(quick, name=name, overrides={**QUICK, "updates": args.updates, **values},
                      checkpoint_every=args.every, fit_heldout=0)
    run_dir = Path(args.run_dir) / f"{args.task}__{args.method}__{name}"
    curve, began, scoring_cpu = [], time.time(), 0.0
    cpu0 = time.process_time()

    def score(event: str, counters: dict) -> None:
        nonlocal scoring_cpu
        if event != "checkpoint":
            return
        scored = time.process_time()
        policy = load_policy(run_dir)
        demos = policy.stack.config.demos
        acc = fit_scores(policy, args.task, demos, args.demo_dir, args.heldout, args.execute)
        final = counters["updates"] == args.updates
        if args.episodes or (final and args.breakdown):
            env = tasks.make(args.task, camera_set=policy.camera_set, **BACKEND)  # as `evaluator.evaluate` builds it
            try:
                records = evaluator.evaluate(policy, args.task, args.seed, args.episodes, env) if args.episodes else []
                if final and args.breakdown:
                    train_scenes = list(range(args.breakdown))
                    scenes = {"train": (evaluator.run_episodes(env, policy, train_scenes), train_scenes),
                              "eval": (records, [r.env_seed for r in records])}
                    breakdown(scenes, env)
                    acc.update({f"train_scenes/{k}": v for k, v in summary_of(scenes["train"][0]).items()})
            finally:
                env.close()
            acc.update({f"eval/{k}": v for k, v in summary_of(records).items()})
        train_cpu = scored - cpu0 - scoring_cpu
        scoring_cpu += time.process_time() - scored
        curve.append({"updates": counters["updates"], "wall_s": round(time.time() - began, 1),
                      "train_cpu_s": round(train_cpu, 1), **acc})
        print(json.dumps(curve[-1]), flush=True)

    def breakdown(scenes: dict, env) -> None:
        """Write every act step of `scenes` (name -> (records, env seeds)) to <run>.steps.csv; print per waypoint."""
        tables = []
        for name, (records, seeds) in scenes.items():
            keyframes = scene_keyframes(env, seeds)
            steps = step_table(records, keyframes)
            tables.append(steps.assign(scenes=name))
            print(f"-- {name} scenes {seeds[:1]}..{seeds[-1:]}: per waypoint\n"
                  f"{waypoint_table(steps, keyframes).round(2).to_string()}", flush=True)
        atomic_write_text(run_dir.parent / f"{run_dir.name}.steps.csv", pd.concat(tables).to_csv(index=False))

    train(args.task, args.method, args.seed, profile, run_dir, demo_root=args.demo_dir, progress=False, callback=score)
    atomic_write_text(run_dir.parent / f"{run_dir.name}.curve.json", json.dumps(curve, indent=1))


if __name__ == "__main__":
    main()
