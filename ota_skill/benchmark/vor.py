"""The paper's Viewpoint Occlusion Rate (``python -m ota_skill.vor --task <name> | --all``).

VOR of a viewpoint (paper Eq. 7) = (1/L) sum_l sum_k E^{l,k}: the ROI occupancy entropy at
the k-th acting keyframe of demo l, seen from that viewpoint after the viewpoint stage. The
ROI is the 0.25 m cube around the gripper's next target (the authors' ``roi_size``); the
entropy comes from a fresh ray-cast occupancy grid of the one view at the released code's
resolution (``evaluator.MEASURE_OCCUPANCY``: 2 cm voxels over the 1 m scene, a ray per pixel,
128 samples per ray). Each
camera's VOR is normalised by the demo viewpoint's ("demo" row = 1). The stored demo states
are re-rendered from every camera, so this needs the demos of ``python -m ota_skill.demos``.
Writes ``<out>/vor.csv`` and the bar chart ``<out>/vor.png`` (the paper's Fig. 4).
"""

from __future__ import annotations

import io
from pathlib import Path

import pandas as pd
import torch

from ota_skill import tasks
from ota_skill.demos.collection import collect
from ota_skill.demos.storage import DEFAULT_ROOT, DemoStore
from ota_skill.evaluation.evaluator import roi_entropy_of
from ota_skill.utils.files import atomic_write
from ota_skill.versions import task_version

FIXED = ("front", "overhead", "wrist")
"""The RLBench default cameras compared with the demo viewpoint."""


def keyframe_entropies(task: str, demos: int, root=DEFAULT_ROOT, bar=None) -> pd.DataFrame:
    """ROI entropy per (demo seed, keyframe, camera) for the first `demos` successful demo seeds; a progress bar
    (tqdm) `bar`, when given, names the task and counts the demos."""
    if bar is not None:
        bar.set_description(f"{task}: demos")
    collect(task, demos, root=root, quiet=True)
    store = DemoStore(task, task_version(tasks.env_class(task)), root)
    seeds = store.successes()[:demos]
    env = tasks.make(task, camera_set="front+overhead+wrist+active", render_backend="cpu")
    base = env.unwrapped
    rows = []
    if bar is not None:
        bar.set_description(f"{task}: entropies")
    for seed in seeds:
        ep = store.read(seed)
        env.reset(seed=seed)
        acting = [f for f in ep.frames if f.keyframe and f.stage == 1]
        for frame in acting:
            base.set_state(torch.as_tensor(frame.state)[None])
            obs = base.get_obs()
            target = torch.as_tensor(ep.pose_actions[frame.waypoint][:3])[None]
            for cam, name in [*((c, c) for c in FIXED), ("active", "demo")]:
                rows.append(dict(task=task, seed=seed, keyframe=frame.waypoint, camera=name,
                                 entropy=roi_entropy_of(base, obs, target, cam)))
        if bar is not None:
            bar.update()
    env.close()
    return pd.DataFrame(rows)


def vor_table(entropies: pd.DataFrame) -> pd.DataFrame:
    """VOR per (task, camera) = mean over demos of the summed keyframe entropies, and normalised by 'demo'."""
    per_demo = entropies.groupby(["task", "camera", "seed"])["entropy"].sum()
    vor = per_demo.groupby(["task", "camera"]).mean().rename("vor").reset_index()
    demo = vor[vor.camera == "demo"].set_index("task")["vor"]
    vor["normalised"] = vor["vor"] / vor["task"].map(demo)
    vor["demos"] = entropies.groupby("task")["seed"].nunique().reindex(vor["task"]).to_numpy()
    return vor


def plot(vor: pd.DataFrame, path: Path) -> None:
    """Grouped bars of normalised VOR per task and camera, written atomically."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    table = vor.pivot(index="task", columns="camera", values="normalised")[[*FIXED, "demo"]]
    ax = table.plot.bar(figsize=(9, 3.5), width=0.8)
    ax.axhline(1.0, color="k", lw=0.8, ls="--")
    ax.set_ylabel("normalised VOR")
    ax.set_title("Viewpoint occlusion rate, normalised by the demo viewpoint")
    plt.tight_layout()
    buf = io.BytesIO()
    plt.savefig(buf, format="png", dpi=120)
    plt.close()
    atomic_write(path, lambda f: f.write(buf.getvalue()))
