"""The generated tables of the fit measurements (docs/results.md): learning curves' fit and success check by check
(`fit_table`), summed up over training seeds (`fit_seeds_table`), and the waypoint-offset probe
(`waypoint_offset_table`); and the rounding every generated table uses (`half_up`)."""
import json
import re
from decimal import ROUND_HALF_UP, Decimal
from pathlib import Path

import pandas as pd

from ota_skill.leaderboard.display import markdown_table
from ota_skill.names import paper_name


def half_up(x: float, digits: int) -> str:
    """x rounded half up at `digits` decimals, from its shortest decimal form."""
    return str(Decimal(repr(float(x))).quantize(Decimal(1).scaleb(-digits), rounding=ROUND_HALF_UP))


CURVE_NAME = re.compile(r"^(?P<task>[a-z_]+)__(?P<method>[a-z_0-9]+)__quick-(?P<updates>\d+)"
                        r"(?P<sets>(-[a-z_]+[a-z0-9.]+)*?)(-seed(?P<seed>\d+))?\.curve\.json$")
"""A learning curve's file name (`benchmarks/learning_curve.py`): quick's settings with the update count, the
``--set`` changes (``-nbp_margin_lambda1.0``; none in a plain curve) and the seed."""


def fit_table(folder: Path) -> str:
    """How each run of `folder` fits its demos and succeeds at every check (`benchmarks/learning_curve.py
    --updates 1000 --every 250 --episodes 10 --execute --breakdown 10 --set ...`): per check, NBP within one voxel on
    the training / held-out demos, the mean rotation error on the training demos, the depth-0 ROI within one voxel
    on the training demos (and, where the run scored it, the first view's azimuth within one bin) and SR on the
    evaluation seeds; last, SR on the training scenes at the end."""
    rows = []
    for path in sorted(folder.glob("*.curve.json")):
        if not (m := CURVE_NAME.match(path.name)):
            raise ValueError(f"{path}: not a learning curve's name (<task>__<method>__quick-<updates>...)")
        curve = json.loads(path.read_text())

        def cell(c: dict) -> str:
            fit = " / ".join(half_up(c[f"fit/{part}/nbp/voxel_within_1"], 2) for part in ("train", "heldout"))
            view = c.get("fit/train/nbv/first/phi_within_1")
            view = "" if view is None else f", view 1 {half_up(view, 2)}"
            return (f"{fit}, {half_up(c['fit/train/nbp/rotation_error_deg'], 0)} deg, "
                    f"ROI {half_up(c['fit/train/nbv/voxel_within_1'], 2)}{view}; SR {half_up(c['eval/sr'], 1)}")

        rows.append({"task": m["task"], "method": paper_name.get(m["method"], m["method"]),
                     "variant": m["sets"].lstrip("-") or "standard's settings", "seed": int(m["seed"] or 0),
                     **{f"at {c['updates']}": cell(c) for c in curve},
                     "SR on the training scenes": half_up(curve[-1]["train_scenes/sr"], 1)
                     if "train_scenes/sr" in curve[-1] else ""})
    return markdown_table(pd.DataFrame(rows).fillna(""))


def fit_seeds_table(folder: Path) -> str:
    """`fit_table`'s runs of `folder` summed up over their training seeds, per task, method and variant: at the last
    check the mean NBP within one voxel on the training / held-out demos (the lowest seed's in brackets), the mean
    rotation error (the highest), the gripper (the lowest); the largest fall of the training fit between two checks
    of a run; SR on the evaluation seeds at the first and the last check and on the training scenes at the end (mean,
    with the range over the seeds)."""
    runs = []
    for path in sorted(folder.glob("*.curve.json")):
        if not (m := CURVE_NAME.match(path.name)):
            raise ValueError(f"{path}: not a learning curve's name (<task>__<method>__quick-<updates>...)")
        curve = json.loads(path.read_text())
        train = [c["fit/train/nbp/voxel_within_1"] for c in curve]
        last = curve[-1]
        runs.append({"task": m["task"], "method": paper_name.get(m["method"], m["method"]),
                     "variant": m["sets"].lstrip("-") or "standard's settings", "seed": int(m["seed"] or 0),
                     "train": last["fit/train/nbp/voxel_within_1"], "heldout": last["fit/heldout/nbp/voxel_within_1"],
                     "rotation": last["fit/train/nbp/rotation_error_deg"], "gripper": last["fit/train/nbp/gripper"],
                     "fall": max([0.0, *(a - b for a, b in zip(train, train[1:]))]),
                     "first": curve[0]["eval/sr"], "sr": last["eval/sr"],
                     "scenes": last.get("train_scenes/sr", float("nan")), "updates": (curve[0]["updates"],
                                                                                      last["updates"])})

    def spread(x: pd.Series, digits: int = 1) -> str:
        if x.isna().all():
            return ""
        return f"{half_up(x.mean(), 2)} ({half_up(x.min(), digits)}-{half_up(x.max(), digits)})"

    rows = []
    for (task, method, variant), g in pd.DataFrame(runs).groupby(["task", "method", "variant"], sort=True):
        first, last = g.updates.iloc[0]
        fit = " / ".join(f"{half_up(x.mean(), 2)} ({half_up(x.min(), 2)})" for x in (g.train, g.heldout))
        rows.append({"task": task, "method": method, "variant": variant,
                     "seeds": " ".join(str(s) for s in sorted(g.seed)), f"fit at {last}: train / held-out": fit,
                     "rotation (deg)": f"{half_up(g.rotation.mean(), 1)} ({half_up(g.rotation.max(), 1)})",
                     "gripper": f"{half_up(g.gripper.mean(), 2)} ({half_up(g.gripper.min(), 2)})",
                     "largest fall": half_up(g.fall.max(), 2),
                     f"SR at {first}": spread(g["first"]), f"SR at {last}": spread(g.sr),
                     "SR on the training scenes": spread(g.scenes)})
    return markdown_table(pd.DataFrame(rows))


RUN_NAME = re.compile(r"^(?P<task>[a-z_]+)__(?P<method>[a-z_0-9]+)__quick-(?P<updates>\d+)-?(?P<sets>.*?)\.csv$")
"""A per-run measurement's file name: the run directory's name (`benchmarks/learning_curve.py`) and ``.csv``."""


def waypoint_offset_table(folder: Path) -> str:
    """Per run of `folder` (`benchmarks/waypoint_offset.py`): where the policy sends the waypoint it decides after the
    demo's previous waypoint moved by nothing or 1 cm along one axis, and after its own (median distance from the
    demo's target over the scenes, cm, and in brackets the share of scenes more than 5 cm off)."""
    rows = []
    for path in sorted(folder.glob("*.csv")):
        if not (m := RUN_NAME.match(path.name)):
            raise ValueError(f"{path}: not a run's name (<task>__<method>__quick-<updates>...)")
        df = pd.read_csv(path)
        by = df.groupby("start", sort=False).target_cm
        cells = {start: f"{half_up(g.median(), 1)} ({half_up((g > 5).mean(), 1)})" for start, g in by}
        rows.append({"task": m["task"], "method": paper_name.get(m["method"], m["method"]),
                     "variant": m["sets"] or "standard's settings", "scenes": df.seed.nunique(), **cells})
    return markdown_table(pd.DataFrame(rows))
