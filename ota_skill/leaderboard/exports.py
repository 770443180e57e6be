"""An exported training run (`python -m ota_skill.submissions export`) against the results row of the run it names.

An export's `run.json` names its run (method, task, training seed, profile, updates). Its rows and that run's row
are evaluated on the same env seeds, so the same weights act alike from the first step: the first gripper target
of each episode agrees (to `SAME_TARGET` m; torch's thread count moves it far less). `comparison` says whether they
agree, and why not where they do not: other weights (the row comes from another training of the run than the one
exported), or the same policy evaluated by other code.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from ota_skill.evaluation.metrics import EpisodeRecord
from ota_skill.leaderboard.blocks import Entry
from ota_skill.leaderboard.display import method_label

SAME_TARGET = 1e-3
"""Largest distance (m) between two first gripper targets taken for the same action."""


def first_targets_alike(a: list[EpisodeRecord], b: list[EpisodeRecord]) -> tuple[int, int]:
    """(episodes whose first gripper targets lie within `SAME_TARGET`, episodes compared): those of `a` and `b` with
    the same env seed and a first act step in both."""
    seeds = {r.env_seed: r for r in b if r.env_seed is not None and r.targets}
    pairs = [(r, seeds[r.env_seed]) for r in a if r.env_seed in seeds and r.targets]
    alike = sum(float(np.linalg.norm(np.subtract(x.targets[0][:3], y.targets[0][:3]))) <= SAME_TARGET
                for x, y in pairs)
    return alike, len(pairs)


def _row_text(row) -> str:
    """A row's SR, run id, commit and date."""
    return f"SR {row.sr:.2f} (run `{row.run_id}`, commit `{row.git_commit[:7]}`, evaluated {row.date[:16]})"


def comparison(entry: Entry, run: dict, df: pd.DataFrame, records: dict[str, list[EpisodeRecord]]) -> str:
    """One line on an export's rows against the results row of the run its `run.json` names."""
    method, task, seed, profile = run["method"], run["task"], int(run["seed"]), run["profile"]
    label = method_label(entry.method, True)
    head = (f"{label} is the export of {method_label(method, False)} on {task} (training seed {seed}, profile "
            f"`{profile}`, {run.get('updates', '?')} updates; its `run.json`)")
    mine = entry.rows[(entry.rows.task == task) & (entry.rows.seed == seed)]
    source = df[(df.method == method) & ~df.submission & (df.task == task) & (df.seed == seed)
                & (df.profile == profile) & (df.updates == run.get("updates", -1))]
    if mine.empty or source.empty:
        return f"{head}: {'its rows lack that task and seed' if mine.empty else 'the results have no row of that run'}."
    ours, theirs = mine.iloc[0], source.iloc[0]
    text = f"{head}: {_row_text(ours)} against that run's row, {_row_text(theirs)}"
    if ours.run_id not in records or theirs.run_id not in records:
        return f"{text}; without both rows' episodes the leaderboard cannot tell whether the weights are the same."
    alike, n = first_targets_alike(records[ours.run_id], records[theirs.run_id])
    if n and alike == n:
        verdict = ("they agree, episode for episode" if ours.sr == theirs.sr else
                   "the same policy (every first gripper target alike), evaluated by other code")
    elif n:
        verdict = (f"{n - alike} of {n} episodes' first gripper targets differ (same env seeds), so the export holds "
                   "other weights than that row's run: the row comes from another training of that run (the export "
                   "is not re-made when the grid retrains it); re-export the run to compare")
    else:
        verdict = "no episode of both has the same env seed, so they cannot be compared"
    return f"{text}; {verdict}."
