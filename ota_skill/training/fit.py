"""How well a run fits its demos: keyframe scores on its own training demos and on held-out ones (`fit_scores`); what
happened at each demo waypoint of its closed-loop episodes is `ota_skill.evaluation.waypoints`.

`fit_scores` keeps the scores the fit is judged by (`FIT_SCORES`, from `accuracy.keyframe_accuracy`) as
``fit/train/<score>`` (the run's demo seeds, 0 .. demos - 1) and ``fit/heldout/<score>`` (the `HELDOUT` seeds after
them), with `nbp/would_execute` on the held-out keyframes.
"""

from __future__ import annotations

import json
from pathlib import Path

from ota_skill.agents.stack import TrainedPolicy
from ota_skill.demos.storage import DEFAULT_ROOT
from ota_skill.training.accuracy import keyframe_accuracy

HELDOUT = 10
"""Held-out demos a fit is scored on: the seeds right after the training demos'."""
FIT_SCORES = ("nbp/voxel", "nbp/voxel_within_1", "nbp/rotation", "nbp/rot_z", "nbp/rotation_error_deg", "nbp/gripper",
              "nbp/position_error_cm", "nbp/chained_within_1", "nbp/chained_position_error_cm",
              "nbp/chained_rotation_error_deg", "nbp/would_execute",
              "nbv/voxel_within_1", "nbv/theta", "nbv/phi",
              "nbv/phi_within_1", "nbp/first/chained_within_1", "nbp/first/rotation_error_deg", "nbv/first/phi",
              "nbv/first/phi_within_1")
"""What a fit is judged by: the NBP's voxel (exact, within one), rotation (all three bins, the yaw bin, the angle),
gripper, the decoded target's distance, the same chained behind the depth-0 layer's own ROI, whether it would
execute (held out only), and the NBV's ROI voxel and viewpoint bins (phi also within one bin); then the first
waypoint's chained target, rotation and view apart (a closed loop passes it before any other, and the mean over
waypoints hides it)."""


def fit_scores(policy: TrainedPolicy, task: str, demos: int, root=DEFAULT_ROOT, heldout: int = HELDOUT,
               execute: bool = True) -> dict[str, float]:
    """`FIT_SCORES` on the training demos (seeds 0 .. demos - 1) and `heldout` demos after them, as
    ``fit/train/...`` and ``fit/heldout/...`` (a score a layer lacks, e.g. viewpoint bins without a viewpoint head,
    is left out)."""
    out = {}
    for part, seeds, executed in (("train", range(demos), False), ("heldout", range(demos, demos + heldout), execute)):
        if not seeds:
            continue
        scores = keyframe_accuracy(policy, task, list(seeds), root, execute=executed)
        out |= {f"fit/{part}/{k}": scores[k] for k in FIT_SCORES if k in scores}
        out[f"fit/{part}/transitions"] = scores["transitions"]
    return out


LOGGED = {"fit_train": "fit/train/nbp/voxel_within_1", "fit_heldout": "fit/heldout/nbp/voxel_within_1",
          "fit_rotation_deg": "fit/train/nbp/rotation_error_deg", "fit_gripper": "fit/train/nbp/gripper"}
"""Results column (`leaderboard.schema.LOGGED_FIT`) -> the ``fit/...`` metrics key it is read from."""


def logged_fit(run_dir: str | Path, updates: int) -> dict[str, float]:
    """The results row's fit columns (`LOGGED`) from a run's ``fit/...`` metrics row at `updates`: NBP within one
    voxel on the training and the held-out demos, its rotation error (deg) and gripper on the training demos (empty:
    the run scored none there; a key the row lacks is left out)."""
    path = Path(run_dir) / "metrics.jsonl"
    rows = [json.loads(x) for x in path.read_text().splitlines() if x.strip()] if path.exists() else []
    scored = [r for r in rows if r.get("update") == updates and LOGGED["fit_train"] in r]
    if not scored:
        return {}
    return {column: scored[-1][key] for column, key in LOGGED.items() if key in scored[-1]}
