"""``python -m ota_skill.evaluate --run <run dir> | --submission <folder> --task <name>``: the evaluation protocol
(`ota_skill.evaluation.evaluator`) on one trained run or submission.

Prints its metrics and can write its per-episode records (``--records``, `ota_skill.evaluation.episodes`) and one
video per episode (``--video``, `ota_skill.evaluation.videos`). A trained run's policy is loaded without the trainer
(`ota_skill.agents.stack.load_policy`); a submission's runs in its own process, validated first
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
    p.add_argument("--video", type=Path, metavar="DIR", help="write one mp4 per episode into DIR")
    p.add_argument("--records", type=Path, metavar="JSONL", help="write the per-episode records to JSONL")
    return p


def main(argv: list[str] | None = None) -> int:
    """`python -m ota_skill.evaluate`: the protocol on one trained run or submission; prints its metrics."""
    p = parser()
    args = p.parse_args(argv)
    if args.episodes < 1 or args.seed_index < 0:
        p.error("--episodes must be >= 1 and --seed-index >= 0")
    from tqdm import tqdm

    from ota_skill import tasks
    from ota_skill.agents.stack import load_policy
    from ota_skill.evaluation import episodes as episode_files
    from ota_skill.evaluation.evaluator import evaluate
    from ota_skill.evaluation.metrics import LOOKING, METRICS, summarise
    from ota_skill.submissions import SubmissionError, build_policy, read_manifest

    env = None
    if args.run is not None:
        if not (args.run / "config.json").is_file():
            p.error(f"{args.run}: no config.json; pass a run directory that ota_skill.train wrote")
        task = json.loads((args.run / "config.json").read_text())["task"]
        if args.task not in (None, task):
            p.error(f"{args.run} was trained on {task}, not {args.task}")
        policy, name = load_policy(args.run), json.loads((args.run / "config.json").read_text())["method"]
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
        env = tasks.make(task, camera_set=sub.camera_set, render_backend="cpu")
        if sub.privileged:
            policy.bind(env)
    bar = tqdm(total=args.episodes, desc=f"{name} on {task}", unit="episode", dynamic_ncols=True)
    try:
        records = evaluate(policy, task, args.seed_index, args.episodes, env=env, video_dir=args.video,
                           on_episode=lambda record: bar.update())
    finally:
        bar.close()
        if env is not None:
            env.close()
    summary = summarise(records)
    print(f"{name} on {task}, seed index {args.seed_index}, {args.episodes} episodes:")
    for m in METRICS + LOOKING:
        print(f"  {m:18s} {summary[m]:.4g}")
    if args.records is not None:
        episode_files.write_records(args.records, records, method=name, task=task, seed=args.seed_index,
                                    submission=args.submission is not None, camera_set=policy.camera_set)
        print(f"wrote {args.records}")
    if args.video is not None:
        print(f"wrote {args.episodes} videos into {args.video}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
