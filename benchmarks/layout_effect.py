"""What moving each task's robot within reach changed (issue 28): SR and how the episodes ended, before and after.

Run: python3 benchmarks/layout_effect.py [--rows benchmarks/results/layout_before_after.csv]
     [--episodes benchmarks/results/episodes]
Reads bench rows with a ``layout`` column (``before``: ManiSkill's base for every task, main at b9347c8;
``after``: each task's ``ROBOT_ADVANCE``) and their per-episode records (``<episodes>/<profile>/<run_id>.jsonl``),
and prints per layout, method and task the mean SR over the training seeds and the share of episodes that ended
on an IK failure and on a target out of the workspace (below the table), then the same pooled over the tasks.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pandas as pd

ENDS = {"ik_failed": "ik_failure", "out_of_workspace": "out_of_workspace"}
"""Last status of an episode that ended on an invalid action -> the column counting it."""


def episode_ends(rows: pd.DataFrame, episodes: Path) -> pd.DataFrame:
    """One row per evaluated episode: layout, method, task, seed, success and how it ended."""
    out = []
    for r in rows.itertuples():
        for line in (episodes / r.profile / f"{r.run_id}.jsonl").read_text().splitlines():
            e = json.loads(line)
            last = e["statuses"][-1] if e["end"] == "execution_failure" else None
            out.append(dict(layout=r.layout, method=r.method, task=r.task, seed=r.seed, success=e["success"],
                            **{col: last == status for status, col in ENDS.items()}))
    return pd.DataFrame(out)


def summary(ends: pd.DataFrame, by: list[str]) -> pd.DataFrame:
    """Mean SR, IK-failure share and out-of-workspace share over the episodes of each group, and their count."""
    g = ends.groupby(by, sort=False)
    return pd.DataFrame({"episodes": g.size(), "sr": g.success.mean(), "ik_failure": g.ik_failure.mean(),
                         "out_of_workspace": g.out_of_workspace.mean()}).reset_index()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rows", default="benchmarks/results/layout_before_after.csv")
    p.add_argument("--episodes", default="benchmarks/results/episodes")
    args = p.parse_args()
    rows = pd.read_csv(args.rows)
    ends = episode_ends(rows, Path(args.episodes))
    by_seed = ends.groupby(["layout", "method", "task", "seed"]).success.mean()
    assert (by_seed.reset_index().merge(rows, on=["layout", "method", "task", "seed"])
            .eval("abs(success - sr) < 1e-9").all()), "episode records disagree with the rows' SR"
    print(summary(ends, ["method", "task", "layout"]).to_markdown(index=False, floatfmt=".2f"))
    print()
    print(summary(ends, ["method", "layout"]).to_markdown(index=False, floatfmt=".2f"))


if __name__ == "__main__":
    main()
