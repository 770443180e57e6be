"""What the policy process's sandbox costs an evaluation: its start and its episodes, with and without the sandbox.

Run: python3 benchmarks/bench_sandbox.py [--submission leaderboard/submissions/c2f_front_quick_export]
     [--task press_switch] [--episodes 10] [--repeats 2] [--calls 200]
For each repeat, in turn sandboxed and not (`sandbox.unavailable` patched to say no, as on a machine without
bubblewrap), it starts the submission's `RemotePolicy` (process, import, build), times `--calls` bare reset calls
(the round trip through the connection) and runs `--episodes` episodes on the public seeds with
`evaluation.evaluator.run_episode`, as `ota-bench --submission` does, one env shared by both. The yardstick is
`overhead`: the sandbox's cost per episode (its extra start spread over one seed's episodes, as a lower bound on
how many one process serves, plus its extra time per episode) over the episode's wall time without it; the issue's
target is under 0.05. Wall seconds on a shared machine are noisy: the repeats alternate the order, and each figure
is the least over the repeats (the run the machine disturbed least).
"""

from __future__ import annotations

import argparse
import time
import warnings
from unittest import mock

from ota_skill import tasks
from ota_skill.evaluation.evaluator import run_episode
from ota_skill.protocol import eval_seeds
from ota_skill.submissions import RemotePolicy, read_manifest, sandbox


def measure(folder: str, task: str, env, episodes: int, calls: int) -> dict[str, float]:
    """Seconds to start the policy, per bare call and per episode, in whichever mode `sandbox` is in now."""
    sub = read_manifest(folder)
    t0 = time.perf_counter()
    policy = RemotePolicy(sub, task)
    started = time.perf_counter() - t0
    try:
        t0 = time.perf_counter()
        for _ in range(calls):
            policy.reset()
        call = (time.perf_counter() - t0) / calls
        policy.bind(env)
        t0 = time.perf_counter()
        for seed in eval_seeds(0, episodes):
            run_episode(env, policy, seed)
        episode = (time.perf_counter() - t0) / episodes
    finally:
        policy.close()
    return {"start_s": started, "call_ms": call * 1e3, "episode_s": episode}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--submission", default="leaderboard/submissions/c2f_front_quick_export")
    p.add_argument("--task", default="press_switch")
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--calls", type=int, default=200)
    args = p.parse_args()
    if (reason := sandbox.unavailable()) is not None:
        raise SystemExit(f"bench_sandbox: no sandbox can be made here ({reason}); nothing to compare")
    env = tasks.make(args.task, camera_set=read_manifest(args.submission).camera_set, render_backend="cpu")
    runs: dict[str, list[dict]] = {"sandboxed": [], "plain": []}
    try:
        for r in range(args.repeats):
            for mode in (("sandboxed", "plain") if r % 2 == 0 else ("plain", "sandboxed")):
                with warnings.catch_warnings(), mock.patch.object(
                        sandbox, "unavailable", return_value=None if mode == "sandboxed" else "off, to compare"):
                    warnings.simplefilter("ignore")
                    runs[mode].append(measure(args.submission, args.task, env, args.episodes, args.calls))
                print(mode, {k: round(v, 4) for k, v in runs[mode][-1].items()}, flush=True)
    finally:
        env.close()
    least = {mode: {k: min(m[k] for m in ms) for k in ms[0]} for mode, ms in runs.items()}
    box, plain = least["sandboxed"], least["plain"]
    cost = (box["start_s"] - plain["start_s"]) / args.episodes + box["episode_s"] - plain["episode_s"]
    print(f"least over {args.repeats} repeat(s) of {args.episodes} episode(s) on {args.task}: start "
          f"{box['start_s']:.2f} s sandboxed / {plain['start_s']:.2f} s plain, call {box['call_ms']:.3f} / "
          f"{plain['call_ms']:.3f} ms, episode {box['episode_s']:.3f} / {plain['episode_s']:.3f} s; sandbox cost "
          f"{cost:+.3f} s an episode, overhead {cost / plain['episode_s']:+.3f} of an episode (target < 0.05)")


if __name__ == "__main__":
    main()
