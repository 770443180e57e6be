"""``python -m ota_skill.evaluate --run <run dir> | --submission <folder> --task <name>``: the evaluation protocol
(`ota_skill.evaluation.evaluator`) on one trained run or submission.

Prints its metrics and can write its per-episode records (``--records``, `ota_skill.evaluation.episodes`) and one
video per episode (``--video``, `ota_skill.evaluation.videos`). ``--scenes train`` plays a run on the scenes of its own
training demos instead (env seeds 0 .. episodes - 1), and ``--waypoints`` prints what happened at each demo waypoint
(`ota_skill.evaluation.waypoints`; ``--steps CSV`` writes every act step against its keyframe).

A trained run's policy is loaded without the trainer (`ota_skill.agents.stack.load_policy`), at its last checkpoint or
one it kept (``--updates``); a submission's runs in its own process, validated first
(`ota_skill.submissions.build_policy`).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ota_skill.names import RUN_LAYOUT, RUNS_ROOT, TASKS
from ota_skill.utils.cli import prog


def parser() -> argparse.ArgumentParser:
    """The command line (light: the simulator and torch load after parsing)."""
    p = argparse.ArgumentParser(prog=prog("ota_skill.evaluate"), description=main.__doc__)
    source = p.add_mutually_exclusive_group(required=True)
    source.add_argument("--run", type=Path, help=f"a trained run directory ({RUNS_ROOT}/{RUN_LAYOUT})")
    source.add_argument("--submission", type=Path, help="a submission folder (leaderboard/submissions/<name>)")
    p.add_argument("--task", help=f"task name, one of {', '.join(TASKS)} (a run directory knows its own)")
    p.add_argument("--seed-index", type=int, default=0, help="evaluation seed index (default 0; eval_seeds)")
    p.add_argument("--episodes", type=int, default=10, help="episodes (default 10)")
    p.add_argument("--updates", type=int, help="a run's checkpoint kept at these updates (default: its last)")
    p.add_argument("--scenes", choices=("eval", "train"), default="eval",
                   help="the evaluation seeds (default), or a run's training scenes: env seeds 0 .. episodes - 1, "
                        "the scenes its first demos were recorded in")
    p.add_argument("--waypoints", action="store_true",
                   help="print, per demo waypoint, the act steps there against the scene's demo keyframe")
    p.add_argument("--steps", type=Path, metavar="CSV", help="write every act step against its keyframe to CSV")
    p.add_argument("--video", type=Path, metavar="DIR", help="write one mp4 per episode into DIR")
    p.add_argument("--records", type=Path, metavar="JSONL", help="write the per-episode records to JSONL")
    return p


def main(argv: list[str] | None = None) -> int:
    """`python -m ota_skill.evaluate`: the protocol on one trained run or submission; prints its metrics."""
    p = parser()
    args = p.parse_args(argv)
    if args.episodes < 1 or args.seed_index < 0:
        p.error("--episodes must be >= 1 and --seed-index >= 0")
    if args.submission is not None and (args.scenes == "train" or args.updates is not None):
        p.error("--scenes train and --updates need a trained run (--run)")
    if args.scenes == "train" and (args.video is not None or args.records is not None):
        p.error("--video and --records keep the evaluation seeds' episodes; leave out --scenes train")
    import pandas as pd
    from tqdm import tqdm

    from ota_skill import tasks
    from ota_skill.agents.checkpoint import kept_checkpoint
    from ota_skill.agents.stack import load_policy
    from ota_skill.evaluation import episodes as episode_files
    from ota_skill.evaluation.evaluator import evaluate, run_episodes
    from ota_skill.evaluation.metrics import LOOKING, METRICS, summarise
    from ota_skill.evaluation.waypoints import scene_keyframes, step_table, waypoint_table
    from ota_skill.protocol import eval_seeds
    from ota_skill.submissions import SubmissionError, build_policy, read_manifest
    from ota_skill.utils.files import atomic_write_text

    if args.run is not None:
        if not (args.run / "config.json").is_file():
            p.error(f"{args.run}: no config.json; pass a run directory that ota_skill.train wrote")
        resolved = json.loads((args.run / "config.json").read_text())
        task, name, demos = resolved["task"], resolved["method"], resolved["config"]["demos"]
        if args.task not in (None, task):
            p.error(f"{args.run} was trained on {task}, not {args.task}")
        if args.scenes == "train" and args.episodes > demos:
            p.error(f"--scenes train: {args.run} trained on {demos} demos, fewer than --episodes {args.episodes}")
        if args.updates is not None and not (args.run / kept_checkpoint(args.updates)).is_file():
            kept = sorted(int(f.stem.split("_")[1]) for f in args.run.glob("checkpoint_*.safetensors"))
            p.error(f"--updates {args.updates}: {args.run} keeps checkpoints at {kept or 'no updates'}; "
                    "leave it out for the last one")
        policy = load_policy(args.run, updates=args.updates)
    else:
        try:
            sub = read_manifest(args.submission)
            task = args.task or (sub.tasks[0] if len(sub.tasks) == 1 else None)
            if task is None:
                p.error(f"--task: the submission declares {list(sub.tasks)}; say which")
            policy, name = build_policy(sub, task), sub.name
        except SubmissionError as e:
            print(f"evaluate: {e}", file=sys.stderr)
            return 2
    breakdown = args.waypoints or args.steps is not None
    env = None  # else `evaluate` builds the protocol's own
    if args.submission is not None or breakdown or args.scenes == "train":
        env = tasks.make(task, camera_set=policy.camera_set, render_backend="cpu")
    if args.submission is not None and sub.privileged:
        policy.bind(env)
    if args.scenes == "train":
        seeds, where = list(range(args.episodes)), f"its training scenes (env seeds 0-{args.episodes - 1})"
    else:
        seeds, where = eval_seeds(args.seed_index, args.episodes), f"seed index {args.seed_index}"
    bar = tqdm(total=args.episodes, desc=f"{name} on {task}", unit="episode", dynamic_ncols=True)
    try:
        if args.scenes == "train":
            records = run_episodes(env, policy, seeds, on_episode=lambda record: bar.update())
        else:
            records = evaluate(policy, task, args.seed_index, args.episodes, env=env, video_dir=args.video,
                               on_episode=lambda record: bar.update())
        keyframes = scene_keyframes(env, seeds) if breakdown else None
    finally:
        bar.close()
        if env is not None:
            env.close()
    summary = summarise(records)
    trained = f", {policy.meta['updates']} updates" if args.run is not None else ""
    print(f"{name} on {task}, {where}, {args.episodes} episodes{trained}:")
    for m in METRICS + LOOKING:
        print(f"  {m:18s} {summary[m]:.4g}")
    if breakdown:
        steps = step_table(records, keyframes)
        if args.waypoints:
            with pd.option_context("display.width", 200, "display.max_columns", None):
                print(waypoint_table(steps, keyframes).round(2).to_string())
        if args.steps is not None:
            atomic_write_text(args.steps, steps.to_csv(index=False))
            print(f"wrote {args.steps}")
    if args.records is not None:
        episode_files.write_records(args.records, records, method=name, task=task, seed=args.seed_index,
                                    submission=args.submission is not None, camera_set=policy.camera_set)
        print(f"wrote {args.records}")
    if args.video is not None:
        print(f"wrote {args.episodes} videos into {args.video}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
