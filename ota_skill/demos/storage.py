"""Demo storage: one HDF5 file per (task, task-code version, seed), written atomically.

Layout of ``<root>/<task>/<version>/seed_<k>.h5``: attributes ``task``, ``seed``,
``success``, ``failure``, ``version``, ``waypoints``; per-frame datasets (first axis = frame)
``state``, ``rgb``, ``depth``, ``intrinsic``, ``extrinsic``, ``tcp_pose``, ``gripper_open``,
``finger_qpos``, ``camera``, ``stage``, ``keyframe``, ``waypoint``; per-waypoint datasets
``view_actions`` (K, 2) and ``pose_actions`` (K, 8). A failed demo is stored without frames,
so the cache remembers it and it is never read as a success.
"""

from __future__ import annotations

import os
from pathlib import Path

import h5py
import numpy as np

from ota_skill.utils.files import atomic_path

from .record import DemoEpisode, Frame

FRAME_FIELDS = tuple(Frame.__dataclass_fields__)
"""Per-frame datasets, in Frame's order."""
DEFAULT_ROOT = Path(os.environ.get("OTA_DEMO_DIR", "demos_cache"))
"""Where demos live unless told otherwise (env var OTA_DEMO_DIR)."""


class DemoStore:
    """The demos of one task at one code version."""

    def __init__(self, task: str, version: str, root: Path | str = DEFAULT_ROOT):
        self.task, self.version = task, version
        self.dir = Path(root) / task / version

    def path(self, seed: int) -> Path:
        """File of one seed's demo."""
        return self.dir / f"seed_{seed}.h5"

    def has(self, seed: int) -> bool:
        """Whether a seed's demo (successful or not) is stored."""
        return self.path(seed).exists()

    def write(self, episode: DemoEpisode) -> Path:
        """Store an episode atomically (temp file in the same folder, fsync, rename)."""
        with atomic_path(self.path(episode.seed)) as tmp, h5py.File(tmp, "w") as f:
            f.attrs.update(task=episode.task, seed=episode.seed, success=episode.success,
                           failure=episode.failure, version=self.version,
                           waypoints=np.array(episode.waypoint_names, dtype="S"))
            if episode.success:
                for name in FRAME_FIELDS:
                    data = np.stack([np.asarray(getattr(fr, name)) for fr in episode.frames])
                    big = data.ndim >= 3
                    f.create_dataset(name, data=data, compression="gzip" if big else None)
                f.create_dataset("view_actions", data=np.stack(episode.view_actions))
                f.create_dataset("pose_actions", data=np.stack(episode.pose_actions))
        return self.path(episode.seed)

    def read(self, seed: int) -> DemoEpisode:
        """Load a stored episode (frames only for successes)."""
        with h5py.File(self.path(seed), "r") as f:
            a = f.attrs
            ep = DemoEpisode(task=str(a["task"]), seed=int(a["seed"]), success=bool(a["success"]),
                             failure=str(a["failure"]), waypoint_names=[w.decode() for w in a["waypoints"]])
            if ep.success:
                cols = {name: f[name][()] for name in FRAME_FIELDS}
                for t in range(len(cols["state"])):
                    ep.frames.append(Frame(**{k: (v[t].item() if v[t].ndim == 0 else v[t]) for k, v in cols.items()}))
                ep.view_actions = list(f["view_actions"][()])
                ep.pose_actions = list(f["pose_actions"][()])
        return ep

    def successes(self) -> list[int]:
        """Seeds whose stored demo succeeded."""
        out = []
        for p in sorted(self.dir.glob("seed_*.h5"), key=lambda p: int(p.stem.split("_")[1])):
            with h5py.File(p, "r") as f:
                if bool(f.attrs["success"]):
                    out.append(int(f.attrs["seed"]))
        return out
