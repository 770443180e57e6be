"""A ManiSkill trajectory file of an OTA task (`maniskill.export_maniskill`) as a LeRobot dataset, without LeRobot.

The layout is LeRobot's dataset format v3.0 (``codebase_version`` "v3.0", what `LeRobotDataset` of LeRobot 0.4
reads), with the pictures as PNG inside the parquet rows (LeRobot's ``image`` dtype; no video)::

    meta/info.json                            codebase version, fps, features (dtype, shape, names), totals, paths
    meta/stats.json                           per feature min, max, mean, std, count, q01, q10, q50, q90, q99
    meta/tasks.parquet                        the task's description (the index) -> task_index
    meta/episodes/chunk-000/file-000.parquet  per episode: its tasks, length, where its frames lie, its stats
    data/chunk-000/file-000.parquet           one row per frame

One frame per env step (an observe or an act phase): the observation before the step's action; the last
observation, which has no action, is left out (as ManiSkill's trajectory dataset does). Columns:
``observation.state`` (`features.STATE`: joints, tool pose, gripper command, viewpoint, phase),
``observation.images.active`` (the moving camera), ``action`` (`ota_skill.sim.actions.FLAT_ACTION`: the phase in
``observation.state`` says which part the env reads), ``next.reward``, ``next.done``, ``next.success``, and LeRobot's
``timestamp``, ``frame_index``, ``episode_index``, ``index``, ``task_index``. The frames are phases, not equal spans
of time: ``timestamp`` is ``frame_index / FPS`` with a nominal `FPS`. Needs pyarrow (``pip install
'ota-skill[lerobot]'``); ``scripts/check_lerobot.sh`` loads a dataset with LeRobot itself, in a venv of its own.
"""

from __future__ import annotations

import io
import json
import shutil
import tempfile
from pathlib import Path

import h5py
import numpy as np

from ota_skill.sim.actions import FLAT_ACTION

from .features import CAMERA, STATE_NAMES, STATE_WIDTH, image, state_vector

CODEBASE_VERSION = "v3.0"
"""The LeRobot dataset format written (`LeRobotDataset.CODEBASE_VERSION` of LeRobot 0.4)."""
FPS = 10
"""Nominal frames per second (`timestamp` = frame_index / FPS): LeRobot asks for one; a frame is a phase."""
ROBOT_TYPE = "panda"
"""``robot_type`` in ``meta/info.json``."""
IMAGE_KEY = f"observation.images.{CAMERA}"
"""The image stream's feature name."""
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
EPISODES_PATH = "meta/episodes/chunk-000/file-000.parquet"
"""Where LeRobot v3.0 keeps the frames and the episodes' metadata (everything here fits in the first file)."""
QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
"""The quantiles LeRobot's stats carry, as ``q01`` ... ``q99``."""
DEFAULT_FEATURES = {"timestamp": "float32", "frame_index": "int64", "episode_index": "int64", "index": "int64",
                    "task_index": "int64"}
"""The features every LeRobot dataset has, shape (1,)."""


def _pyarrow():
    """pyarrow, or an ImportError that says how to get it."""
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        raise ImportError("the LeRobot export writes parquet with pyarrow: pip install 'ota-skill[lerobot]' "
                          "(or pip install pyarrow)") from None
    return pyarrow


def features(height: int, width: int) -> dict:
    """The dataset's features as ``meta/info.json`` lists them."""
    out = {
        "observation.state": {"dtype": "float32", "shape": [STATE_WIDTH], "names": list(STATE_NAMES)},
        IMAGE_KEY: {"dtype": "image", "shape": [height, width, 3], "names": ["height", "width", "channels"]},
        "action": {"dtype": "float32", "shape": [len(FLAT_ACTION)], "names": list(FLAT_ACTION)},
        "next.reward": {"dtype": "float32", "shape": [1], "names": None},
        "next.done": {"dtype": "bool", "shape": [1], "names": None},
        "next.success": {"dtype": "bool", "shape": [1], "names": None},
    }
    return out | {k: {"dtype": dtype, "shape": [1], "names": None} for k, dtype in DEFAULT_FEATURES.items()}


def _frames(traj: h5py.Group, episode: int, first: int) -> dict[str, np.ndarray]:
    """The frames of one stored trajectory as columns (images as (T, H, W, 3) uint8)."""
    from mani_skill.trajectory.dataset import load_h5_data

    actions = traj["actions"][()].astype(np.float32)
    steps = len(actions)
    obs = load_h5_data(traj["obs"])
    success = traj["success"][()] if "success" in traj else np.zeros(steps, bool)
    reward = traj["rewards"][()] if "rewards" in traj else success.astype(np.float32)
    return {
        "observation.state": state_vector(obs)[:steps],
        IMAGE_KEY: np.asarray(image(obs))[:steps],
        "action": actions,
        "next.reward": reward.astype(np.float32),
        "next.done": np.arange(steps) == steps - 1,
        "next.success": success.astype(bool),
        "timestamp": (np.arange(steps) / FPS).astype(np.float32),
        "frame_index": np.arange(steps, dtype=np.int64),
        "episode_index": np.full(steps, episode, dtype=np.int64),
        "index": np.arange(first, first + steps, dtype=np.int64),
        "task_index": np.zeros(steps, dtype=np.int64),
    }


def stats(columns: dict[str, np.ndarray]) -> dict[str, dict[str, list]]:
    """LeRobot's statistics of each column: vectors per dimension, images per channel in [0, 1] as (3, 1, 1)."""
    out = {}
    for key, x in columns.items():
        if key == IMAGE_KEY:
            values = x.reshape(-1, 3).astype(np.float64) / 255.0
        else:
            values = x.reshape(len(x), -1)
        as_float = values.astype(np.float64)
        s = {"min": values.min(0), "max": values.max(0), "mean": as_float.mean(0), "std": as_float.std(0),
             **{f"q{round(q * 100):02d}": np.quantile(as_float, q, axis=0) for q in QUANTILES}}
        if key == IMAGE_KEY:
            s = {k: v.reshape(3, 1, 1) for k, v in s.items()}
        out[key] = {k: v.tolist() for k, v in s.items()} | {"count": [len(x)]}
    return out


def _png(picture: np.ndarray) -> bytes:
    """An (H, W, 3) uint8 picture as PNG bytes."""
    from PIL import Image

    buffer = io.BytesIO()
    Image.fromarray(picture).save(buffer, format="PNG")
    return buffer.getvalue()


def _hf_features(feats: dict) -> dict:
    """The Hugging Face ``datasets`` features of the data columns (kept in the parquet schema, as ``datasets`` does)."""
    out = {}
    for key, ft in feats.items():
        if ft["dtype"] == "image":
            out[key] = {"_type": "Image"}
        elif ft["shape"] == [1]:
            out[key] = {"dtype": ft["dtype"], "_type": "Value"}
        else:
            out[key] = {"feature": {"dtype": ft["dtype"], "_type": "Value"}, "length": ft["shape"][0], "_type": "List"}
    return out


def _data_table(columns: dict[str, np.ndarray], feats: dict):
    """The frames as a pyarrow table in LeRobot's schema: vectors as fixed-size lists, pictures as
    ``{bytes, path}`` structs of PNG, scalars as such."""
    pa = _pyarrow()
    arrays = {}
    for key, ft in feats.items():
        x = columns[key]
        if ft["dtype"] == "image":
            arrays[key] = pa.StructArray.from_arrays(
                [pa.array([_png(p) for p in x], pa.binary()),
                 pa.array([f"frame-{i:06d}.png" for i in columns["frame_index"]], pa.string())], ["bytes", "path"])
        elif ft["shape"] == [1]:
            arrays[key] = pa.array(x.reshape(-1), pa.from_numpy_dtype(np.dtype(ft["dtype"])))
        else:
            flat = pa.array(x.reshape(-1).astype(ft["dtype"]), pa.from_numpy_dtype(np.dtype(ft["dtype"])))
            arrays[key] = pa.FixedSizeListArray.from_arrays(flat, ft["shape"][0])
    table = pa.table(arrays)
    return table.replace_schema_metadata({"huggingface": json.dumps({"info": {"features": _hf_features(feats)}})})


def write_lerobot(trajectory: Path | str, out: Path | str, task: str) -> Path:
    """Write the trajectories of a ManiSkill trajectory file (HDF5 + JSON beside it) of an OTA task as a LeRobot
    dataset in the folder `out` (which must not exist); returns it."""
    import pandas as pd

    pq = _pyarrow().parquet
    trajectory, out = Path(trajectory), Path(out)
    if out.exists():
        raise FileExistsError(f"{out} exists; write the LeRobot dataset into a new folder")
    description = task.replace("_", " ")
    meta = json.loads(trajectory.with_suffix(".json").read_text())
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}."))
    try:
        episodes, parts, first = [], [], 0
        with h5py.File(trajectory, "r") as f:
            for e, episode in enumerate(meta["episodes"]):
                columns = _frames(f[f"traj_{episode['episode_id']}"], e, first)
                parts.append(columns)
                steps = len(columns["action"])
                episodes.append({"episode_index": e, "tasks": [description], "length": steps,
                                 "data/chunk_index": 0, "data/file_index": 0, "dataset_from_index": first,
                                 "dataset_to_index": first + steps,
                                 **{f"stats/{k}/{s}": v for k, st in stats(columns).items() for s, v in st.items()},
                                 "meta/episodes/chunk_index": 0, "meta/episodes/file_index": 0})
                first += steps
        if not parts:
            raise ValueError(f"{trajectory} holds no trajectories")
        columns = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
        feats = features(*columns[IMAGE_KEY].shape[1:3])
        (staging / "data/chunk-000").mkdir(parents=True)
        pq.write_table(_data_table(columns, feats), staging / DATA_PATH.format(chunk_index=0, file_index=0))
        (staging / EPISODES_PATH).parent.mkdir(parents=True)
        pd.DataFrame(episodes).to_parquet(staging / EPISODES_PATH, index=False)
        pd.DataFrame({"task_index": [0]}, index=[description]).to_parquet(staging / "meta/tasks.parquet")
        (staging / "meta/stats.json").write_text(json.dumps(stats(columns), indent=2))
        info = {"codebase_version": CODEBASE_VERSION, "robot_type": ROBOT_TYPE, "total_episodes": len(episodes),
                "total_frames": first, "total_tasks": 1, "chunks_size": 1000, "data_files_size_in_mb": 100,
                "video_files_size_in_mb": 200, "fps": FPS, "splits": {"train": f"0:{len(episodes)}"},
                "data_path": DATA_PATH, "video_path": None, "features": feats,
                "ota_skill": {"env_id": meta["env_info"]["env_id"], "seeds": [e["episode_seed"] for e in
                                                                               meta["episodes"]]}}
        (staging / "meta/info.json").write_text(json.dumps(info, indent=4))
        staging.rename(out)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return out


def export_lerobot(task: str, out: Path | str, root: Path | str | None = None, episodes: int | None = None,
                   quiet: bool = True) -> Path:
    """Export the cached successful demos of a task (the first `episodes`) as a LeRobot dataset in the folder `out`
    (which must not exist): through a ManiSkill trajectory file of obs mode ``rgb`` (`maniskill.export_maniskill`,
    checked against the cache), then `write_lerobot`. Returns `out`."""
    from .maniskill import DEFAULT_ROOT, ExportError, export_maniskill

    out = Path(out)
    if out.exists():
        raise ExportError(f"{out} exists; export the LeRobot dataset into a new folder")
    _pyarrow()  # before minutes of replay
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=out.parent, prefix=f".{out.name}.trajectory.") as tmp:
        path = export_maniskill(task, tmp, DEFAULT_ROOT if root is None else root, episodes, obs_mode="rgb",
                                quiet=quiet)
        return write_lerobot(path, out, task)
