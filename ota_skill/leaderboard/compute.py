"""How each method grows with compute: its mean SR over tasks against training updates, per profile, from the
results rows of a run at several update counts (its checkpoints; `RESULTS_KEY` holds `updates`), beside the paper's
at its 40,000 updates.

`main_rows` picks what Tables I-III show: each run's row at its most updates (the end of its training); the rows at
fewer updates are its checkpoints and appear here only.
"""
from __future__ import annotations

import pandas as pd

from ota_skill.evaluation.metrics import EpisodeRecord
from ota_skill.leaderboard.aggregates import aggregate
from ota_skill.leaderboard.blocks import paper_budget
from ota_skill.leaderboard.display import markdown_table, method_label
from ota_skill.leaderboard.paper import PAPER
from ota_skill.leaderboard.schema import FIT, ON_TRAINING, PROFILES, RUN_KEY
from ota_skill.leaderboard.task_means import interval_name, method_cells
from ota_skill.names import METHODS

PAPER_UPDATES = 40_000
"""The paper's training updates (its released setting, `baselines/ours.json`), where its values are marked."""
POINT_COLUMNS = ("method", "profile", "updates", "source", "tasks", "seeds", "sr", "low", "high", *FIT,
                 *ON_TRAINING)
"""Columns of the compute points (`compute_points`, the figure's data); the fit columns and the SR on the training
scenes are the means of the rows' (`schema.FIT`, `schema.ON_TRAINING`), NaN where no row has them."""


def main_rows(df: pd.DataFrame) -> pd.DataFrame:
    """Each run's row at its most updates: the rows of Tables I-III (the others are the run's checkpoints)."""
    most = df.groupby(list(RUN_KEY)).updates.transform("max")
    return df[df.updates == most]


def compute_points(df: pd.DataFrame, records: dict[str, list[EpisodeRecord]]) -> pd.DataFrame:
    """One point per (method, profile, update count) of the project's methods (mean SR over the tasks with rows
    at that count, its stratified bootstrap interval, the mean fit and SR on the training scenes), then the paper's
    at `PAPER_UPDATES`; `POINT_COLUMNS`."""
    own = df[~df.submission & df.method.isin(METHODS)]
    out = []
    for method in METHODS:
        for profile in PROFILES:
            runs = own[(own.method == method) & (own.profile == profile)]
            for updates in sorted(runs.updates.unique()):
                at = runs[runs.updates == updates]
                cells = method_cells(at, method, False, "sr", records)
                agg = aggregate(cells, interval_name(method, False, profile, "sr", cells))
                low, high = agg.mean_interval or (float("nan"), float("nan"))
                seeds = "/".join(str(n) for n in sorted({len(c.episodes) for c in cells.values()}))
                out.append((method, profile, int(updates), "measured", len(cells), seeds, agg.mean, low, high,
                            *(at[c].mean() for c in FIT + ON_TRAINING)))
        if method in PAPER["sr"] and (own.method == method).any():
            mean, _ = PAPER["sr"][method]["avg"]
            out.append((method, "paper", PAPER_UPDATES, "paper", 8, "3", mean,
                        *[float("nan")] * (2 + len(FIT + ON_TRAINING))))
    return pd.DataFrame(out, columns=list(POINT_COLUMNS))


def _point_text(p) -> str:
    """`mean [low, high] (tasks×seeds)`, the bare mean where there is no interval; then, each where the rows have
    it, `fit train/held-out`, the fit's rotation error and gripper, and the SR on the training scenes, e.g.
    ``0.90 [0.80, 1.00] (2×1); fit 0.98/0.95, 3.1 deg, gripper 0.99; training scenes 0.85``."""
    interval = "" if pd.isna(p.low) else f" [{p.low:.2f}, {p.high:.2f}]"
    fit = [f"fit {p.fit_train:.2f}/{p.fit_heldout:.2f}"] if pd.notna(p.fit_train) else []
    fit += [f"{p.fit_rotation_deg:.1f} deg"] if pd.notna(p.fit_rotation_deg) else []
    fit += [f"gripper {p.fit_gripper:.2f}"] if pd.notna(p.fit_gripper) else []
    parts = [", ".join(fit)] if fit else []
    parts += [f"training scenes {p.train_scenes_sr:.2f}"] if pd.notna(p.train_scenes_sr) else []
    return f"{p.sr:.2f}{interval} ({p.tasks}×{p.seeds})" + "".join(f"; {x}" for x in parts)


def compute_table(points: pd.DataFrame) -> str:
    """Per method and profile, the mean SR at each update count measured (`mean [low, high] (k tasks × seeds)`),
    and the paper's at `PAPER_UPDATES`."""
    measured = points[points.source == "measured"]
    counts = sorted(int(u) for u in measured.updates.unique())
    rows = []
    for (method, profile), g in measured.groupby(["method", "profile"], sort=False):
        at = {int(p.updates): p for p in g.itertuples()}
        cells = [_point_text(at[u]) if u in at else "–" for u in counts]
        paper = points[(points.source == "paper") & (points.method == method)]
        rows.append([method_label(method, False), f"`{profile}`", *cells,
                     f"{paper.sr.iloc[0]:.2f}" if len(paper) else "–"])
    columns = ["Method", "Profile", *(f"SR at {u} updates" for u in counts), f"paper at {PAPER_UPDATES} updates"]
    return markdown_table(pd.DataFrame(rows, columns=columns))


def compute_section(points: pd.DataFrame, figure: str | None) -> str:
    """The markdown of the compute section: what it shows, the table, the figure."""
    text = ("## How each method grows with compute\n\n"
            "Mean SR over the tasks with rows at each update count, with its 95% stratified bootstrap interval "
            "(tasks×seeds per task), per method and profile: a profile's runs evaluated at several update counts "
            "(their checkpoints) give a curve; the last column is the paper's mean over its 8 tasks "
            f"({paper_budget()}).")
    if points.fit_train.notna().any():
        text += (" Beside a mean SR, `fit a/b`: the mean share of the NBP layer's keyframe targets within one voxel "
                 "of the demo's on the runs' own training demos (a) and on held-out demos (b), at those updates "
                 "(`training.fit`).")
    if points.fit_rotation_deg.notna().any() or points.fit_gripper.notna().any():
        text += (" `deg` and `gripper` after it: the mean angle between the NBP's rotation and the demo keyframe's, "
                 "and the share of keyframes with the right gripper, on the training demos.")
    if points.train_scenes_sr.notna().any():
        text += (" `training scenes`: the mean SR of closed-loop episodes on the scenes the training demos were "
                 "recorded in (`Profile.train_scenes`; not the protocol's evaluation seeds).")
    text += f"\n\n{compute_table(points)}"
    return text + (f"\n\n![compute]({figure})" if figure else "")
