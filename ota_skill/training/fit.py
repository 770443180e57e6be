"""How well a run fits its demos: keyframe scores on its own training demos and on held-out ones (`fit_scores`), and,
closed-loop on a task's scenes, what happened at each demo waypoint (`step_table`, `waypoint_table`).

`fit_scores` keeps the scores the fit is judged by (`FIT_SCORES`, from `accuracy.keyframe_accuracy`) as
``fit/train/<score>`` (the run's demo seeds, 0 .. demos - 1) and ``fit/heldout/<score>`` (the `HELDOUT` seeds after
them), with `nbp/would_execute` on the held-out keyframes. `step_table` compares every act step of closed-loop
episodes (on the demo seeds themselves, the scenes a run learnt from, or on evaluation seeds) with the demo keyframe
it was at (`EpisodeRecord.waypoints`, `scene_keyframes`): the target's distance and angle from the keyframe's pose,
the gripper state, the executor's status, whether the task's objects moved and whether the waypoint was passed.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import torch
from mani_skill.utils.geometry.rotation_conversions import quaternion_multiply

from ota_skill.agents.stack import TrainedPolicy
from ota_skill.demos.storage import DEFAULT_ROOT
from ota_skill.evaluation.evaluator import STATUS_NAMES
from ota_skill.sim.executor import INVALID, Status, rotation_error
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


def _turn(target: torch.Tensor, keyframe: torch.Tensor) -> float:
    """Angle (deg) between a target's rotation and a keyframe's, the symmetric grasp (pi about the tool's z) allowed."""
    flipped = quaternion_multiply(target, target.new_tensor([0.0, 0.0, 0.0, 1.0]))  # as `flip_about_tool_axis`
    return math.degrees(min(float(rotation_error(target[None], keyframe[None])),
                            float(rotation_error(flipped[None], keyframe[None]))))


def scene_keyframes(env, seeds: list[int]) -> dict[int, list]:
    """The demo keyframes (`ActiveCameraEnv.demo_keyframes`) of each env seed's scene, in task order."""
    out = {}
    for seed in seeds:
        env.reset(seed=seed)
        out[seed] = env.unwrapped.demo_keyframes()
    return out


def step_table(records: list, keyframes: dict[int, list]) -> pd.DataFrame:
    """One row per act step of closed-loop episodes (`EpisodeRecord`s with `env_seed`s in `keyframes`).

    Columns: seed, step, the waypoint it was at, the target's distance (cm) and angle (deg) from that keyframe's pose,
    whether its gripper state is the keyframe's, the executor's status, whether it was invalid (an execution
    failure) or reached, whether a task object moved, whether the next step is at a later waypoint (or the episode
    succeeded there), the viewpoint it acted from (empty for fixed cameras), and how the episode ended.
    """
    rows = []
    for rec in records:
        kf = {k.name: k for k in keyframes[rec.env_seed]}
        order = list(kf)
        for t, (target, waypoint, status) in enumerate(zip(rec.targets, rec.waypoints, rec.statuses)):
            key = kf[waypoint]
            target, pose = torch.tensor(target, dtype=torch.float64), key.pose[0].double().cpu()
            later = rec.waypoints[t + 1] if t + 1 < len(rec.waypoints) else None
            passed = later is None and rec.success or later is not None and order.index(later) > order.index(waypoint)
            rows.append({"seed": rec.env_seed, "step": t, "waypoint": waypoint,
                         "position_cm": 100 * float((target[:3] - pose[:3]).norm()),
                         "rotation_deg": _turn(target[3:7], pose[3:7]),
                         "gripper_right": bool((target[7] > 0.5) == (float(key.gripper_open[0]) > 0.5)),
                         "status": status, "invalid": status in {STATUS_NAMES[s] for s in INVALID},
                         "reached": status == STATUS_NAMES[Status.REACHED], "interacted": bool(rec.interacted[t]),
                         "passed": bool(passed), "viewpoint": rec.viewpoints[t] if rec.viewpoints else (),
                         "end": rec.end})
    return pd.DataFrame(rows)


def waypoint_table(steps: pd.DataFrame, keyframes: dict[int, list]) -> pd.DataFrame:
    """Per waypoint, in task order: the act steps spent there, the episodes that reached and passed it, and the
    means of `step_table`'s columns over its steps."""
    order = {k.name: i for kf in keyframes.values() for i, k in enumerate(kf)}
    names = sorted(order, key=order.get)
    if steps.empty:
        return pd.DataFrame(index=pd.Index(names, name="waypoint"))
    per = steps.groupby("waypoint")
    table = pd.DataFrame({"steps": per.size(), "episodes_at": per["seed"].nunique(),
                          "episodes_passed": steps[steps.passed].groupby("waypoint")["seed"].nunique(),
                          **{c: per[c].mean() for c in ("position_cm", "rotation_deg", "gripper_right", "reached",
                                                        "invalid", "interacted", "passed")}})
    table = table.reindex(names).fillna({"steps": 0, "episodes_at": 0, "episodes_passed": 0})
    table.index.name = "waypoint"
    return table.astype({"steps": int, "episodes_at": int, "episodes_passed": int})
