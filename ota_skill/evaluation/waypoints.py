"""What happened at each demo waypoint of closed-loop episodes: every act step against the demo keyframe it was at.

`step_table` compares every act step of closed-loop episodes (on the evaluation seeds, or on the demo seeds
themselves, the scenes a run learnt from) with the scene's demo keyframe of the waypoint it was at
(`EpisodeRecord.waypoints`, `scene_keyframes`): the target's distance and angle from the keyframe's pose, the
gripper state, the view's angle from the keyframe's, the executor's status, whether the task's objects moved and
whether the waypoint was passed; `waypoint_table` sums them up per waypoint (``ota-evaluate --waypoints``).
"""

from __future__ import annotations

import math

import pandas as pd
import torch
from mani_skill.utils.geometry.rotation_conversions import quaternion_multiply

from ota_skill.evaluation.evaluator import STATUS_NAMES
from ota_skill.evaluation.metrics import great_circle
from ota_skill.sim.executor import INVALID, Status, rotation_error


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
    succeeded there), the viewpoint it acted from and its angle (deg) from the keyframe's view seen from the
    sphere's centre (`metrics.great_circle`; empty and NaN for fixed cameras), and how the episode ended.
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
                         "view_deg": math.degrees(great_circle(rec.viewpoints[t], key.view[0].tolist()))
                         if rec.viewpoints else math.nan, "end": rec.end})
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
                          **{c: per[c].mean() for c in ("position_cm", "rotation_deg", "view_deg", "gripper_right",
                                                        "reached", "invalid", "interacted", "passed")}})
    table = table.reindex(names).fillna({"steps": 0, "episodes_at": 0, "episodes_passed": 0})
    table.index.name = "waypoint"
    return table.astype({"steps": int, "episodes_at": int, "episodes_passed": int})
