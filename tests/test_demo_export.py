"""Exported demos as the field's tools read them (issue 27), on 2 demos of press_switch: ManiSkill's own
replay_trajectory and trajectory dataset, the LeRobot v3.0 layout read back with pyarrow, and a policy trained on
the export that `submissions validate` accepts."""

from __future__ import annotations

import io
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from mani_skill.trajectory import replay_trajectory
from mani_skill.trajectory.dataset import ManiSkillTrajectoryDataset, load_h5_data
from mani_skill.utils import common

from ota_skill.demos import collect
from ota_skill.demos.__main__ import main as demos_main
from ota_skill.demos.export import ExportError, export_maniskill
from ota_skill.demos.export.features import STATE_NAMES, STATE_WIDTH, state_vector
from ota_skill.sim.actions import FLAT_ACTION
from ota_skill.utils.cli import prog

TASK = "press_switch"
DEMOS = 2
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def demo_dir(tmp_path_factory):
    """A demo cache with the task's first `DEMOS` seeds recorded."""
    root = tmp_path_factory.mktemp("demos")
    ok, failures = collect(TASK, DEMOS, root=root, quiet=True)
    assert ok == DEMOS, failures
    return root


def _export(demo_dir, out, fmt: str) -> None:
    assert demos_main(["export", "--task", TASK, "--format", fmt, "--out", str(out), "--demo-dir", str(demo_dir)]) == 0


@pytest.fixture(scope="module")
def trajectory(demo_dir, tmp_path_factory):
    """`python -m ota_skill.demos export --format maniskill` of the cached demos: the .h5 path."""
    out = tmp_path_factory.mktemp("maniskill")
    _export(demo_dir, out, "maniskill")
    (path,) = out.glob("trajectory.*.h5")
    return path


def _replay(trajectory: Path, **options) -> Path:
    """ManiSkill's replay_trajectory (its `main`, in this process) of a copy of the export; the file it saves."""
    folder = trajectory.parent / ("replay_" + "_".join(f"{k}" for k in options))
    folder.mkdir()
    source = folder / trajectory.name
    shutil.copy(trajectory, source)
    shutil.copy(trajectory.with_suffix(".json"), source.with_suffix(".json"))
    replay_trajectory.main(replay_trajectory.Args(traj_path=str(source), save_traj=True, **options))
    (saved,) = [p for p in folder.glob("trajectory.*.h5") if p != source]
    return saved


def _episodes(path: Path) -> list[dict]:
    return json.loads(path.with_suffix(".json").read_text())["episodes"]


def test_the_export_is_one_maniskill_file_of_the_cached_demos(trajectory):
    meta = json.loads(trajectory.with_suffix(".json").read_text())
    assert meta["env_info"]["env_id"] == "ota_skill:OTA-PressSwitch-v1"
    assert meta["env_info"]["env_kwargs"] == {"obs_mode": "rgb+depth", "reconfiguration_freq": 1}
    assert [e["episode_seed"] for e in meta["episodes"]] == list(range(DEMOS))
    assert all(e["success"] for e in meta["episodes"])
    with h5py.File(trajectory) as f:
        for e in meta["episodes"]:
            actions = f[f"traj_{e['episode_id']}/actions"][()]
            assert actions.shape == (e["elapsed_steps"], len(FLAT_ACTION)) and np.isfinite(actions).all()


def test_maniskill_replay_by_actions_reproduces_every_state(trajectory):
    saved = _replay(trajectory, obs_mode="state")
    assert [e["success"] for e in _episodes(saved)] == [True] * DEMOS
    with h5py.File(trajectory) as a, h5py.File(saved) as b:
        for i in range(DEMOS):
            want = common.flatten_dict_keys(load_h5_data(a[f"traj_{i}/env_states"]))
            got = common.flatten_dict_keys(load_h5_data(b[f"traj_{i}/env_states"]))
            assert want.keys() == got.keys() and all(np.array_equal(want[k], got[k]) for k in want), i


def test_maniskill_replay_by_env_states_renders_and_succeeds(trajectory):
    saved = _replay(trajectory, obs_mode="rgb", use_env_states=True)
    assert [e["success"] for e in _episodes(saved)] == [True] * DEMOS
    with h5py.File(trajectory) as a, h5py.File(saved) as b:
        for i in range(DEMOS):
            want, got = (f[f"traj_{i}/obs/sensor_data/active/rgb"][()] for f in (a, b))
            assert got.shape == want.shape and (got != want).mean() < 1e-3  # a pixel or so after contact


def test_maniskill_trajectory_dataset_reads_finite_actions_and_observations(trajectory):
    data = ManiSkillTrajectoryDataset(str(trajectory))
    steps = sum(e["elapsed_steps"] for e in _episodes(trajectory))  # env steps: observe and act phases
    assert len(data) == steps and data.actions.shape == (steps, len(FLAT_ACTION))
    assert np.isfinite(data.actions).all()
    for key, value in common.flatten_dict_keys(data.obs).items():
        assert len(value) == steps and np.isfinite(value.astype(np.float64)).all(), key
    state = state_vector(data.obs)
    assert state.shape == (steps, STATE_WIDTH) and list(state[:, STATE_NAMES.index("phase")]) == [0, 1] * (steps // 2)
    assert data[0]["obs"]["sensor_data"]["active"]["rgb"].shape == (128, 128, 3)


def test_an_export_that_differs_from_the_cache_is_refused_and_nothing_written(demo_dir, tmp_path):
    cache = tmp_path / "cache"
    shutil.copytree(demo_dir, cache)
    (path,) = cache.glob(f"{TASK}/*/seed_0.h5")
    with h5py.File(path, "r+") as f:
        f["state"][-1, 0] += 1e-3
    with pytest.raises(ExportError, match="seed 0: env states differ .* step 6"):
        export_maniskill(TASK, tmp_path / "out", cache, episodes=1)
    assert list((tmp_path / "out").iterdir()) == []


def test_export_without_cached_demos_says_how_to_record_them(tmp_path, capsys):
    assert demos_main(["export", "--task", TASK, "--format", "maniskill", "--out", str(tmp_path / "out"),
                       "--demo-dir", str(tmp_path / "empty")]) == 2
    assert f"python -m ota_skill.demos --task {TASK}" in capsys.readouterr().err


def test_the_demos_help_names_the_export(capsys):
    with pytest.raises(SystemExit):
        demos_main(["--help"])
    assert f"{prog('ota_skill.demos')} export --task T --format {{maniskill,lerobot}}" in " ".join(
        capsys.readouterr().out.split())


# -- LeRobot ------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def lerobot_dataset(demo_dir, tmp_path_factory):
    """`python -m ota_skill.demos export --format lerobot` of the cached demos: the dataset folder."""
    out = tmp_path_factory.mktemp("lerobot") / TASK
    _export(demo_dir, out, "lerobot")
    return out


def test_the_lerobot_export_follows_the_v3_layout(lerobot_dataset, trajectory):
    pq = pytest.importorskip("pyarrow.parquet")
    import pandas as pd
    from PIL import Image

    root = lerobot_dataset
    info = json.loads((root / "meta/info.json").read_text())
    feats = info["features"]
    assert info["codebase_version"] == "v3.0" and info["video_path"] is None and info["total_episodes"] == DEMOS
    assert feats["observation.state"] == {"dtype": "float32", "shape": [STATE_WIDTH], "names": list(STATE_NAMES)}
    assert feats["action"]["names"] == list(FLAT_ACTION) and feats["observation.images.active"]["dtype"] == "image"
    table = pq.read_table(root / info["data_path"].format(chunk_index=0, file_index=0))
    assert table.column_names == list(feats) and table.num_rows == info["total_frames"]
    assert json.loads(table.schema.metadata[b"huggingface"])["info"]["features"]["observation.images.active"] == {
        "_type": "Image"}
    for key, ft in feats.items():
        kind = table.schema.field(key).type
        if ft["dtype"] == "image":
            assert str(kind) == "struct<bytes: binary, path: string>", key
        elif ft["shape"] != [1]:
            assert kind.list_size == ft["shape"][0] and str(kind.value_type) == "float", key
        else:
            assert str(kind) == {"float32": "float", "int64": "int64", "bool": "bool"}[ft["dtype"]], key
    episodes = pd.read_parquet(root / "meta/episodes/chunk-000/file-000.parquet")
    assert list(episodes["dataset_from_index"]) == [0, *episodes["dataset_to_index"][:-1]]
    assert list(episodes["dataset_to_index"])[-1] == info["total_frames"]
    tasks = pd.read_parquet(root / "meta/tasks.parquet")
    assert list(tasks.index) == ["press switch"] and list(tasks["task_index"]) == [0]
    stats = json.loads((root / "meta/stats.json").read_text())
    assert set(stats) == set(feats) and all(set(s) == {"min", "max", "mean", "std", "count", "q01", "q10", "q50",
                                                        "q90", "q99"} for s in stats.values())
    assert np.shape(stats["observation.images.active"]["mean"]) == (3, 1, 1)
    # the frames are the trajectory's steps: observation before each action, the pictures as PNG
    rows = table.to_pydict()
    data = ManiSkillTrajectoryDataset(str(trajectory))
    assert np.array_equal(np.array(rows["action"], np.float32), data.actions)
    assert np.allclose(np.array(rows["observation.state"]), state_vector(data.obs))
    pictures = np.stack([np.array(Image.open(io.BytesIO(r["bytes"]))) for r in rows["observation.images.active"]])
    assert np.array_equal(pictures, data.obs["sensor_data"]["active"]["rgb"])
    assert rows["index"] == list(range(info["total_frames"])) and sum(rows["next.done"]) == DEMOS
    assert np.allclose(rows["timestamp"], np.array(rows["frame_index"]) / info["fps"])


def test_the_lerobot_export_without_pyarrow_says_how_to_install_it(monkeypatch, tmp_path, demo_dir, capsys):
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    assert demos_main(["export", "--task", TASK, "--format", "lerobot", "--out", str(tmp_path / "ds"),
                       "--demo-dir", str(demo_dir)]) == 2
    assert "pip install 'ota-skill[lerobot]'" in capsys.readouterr().err and not (tmp_path / "ds").exists()


# -- a policy trained on the export, submitted -----------------------------------------------------------
def test_a_policy_trained_on_the_export_passes_validate(trajectory, tmp_path, capsys):
    from ota_skill.submissions.__main__ import main as submissions_main

    folder = tmp_path / "flat_bc"
    proc = subprocess.run([sys.executable, str(REPO / "docs/examples/flat_bc/train.py"), str(trajectory), str(folder),
                           "--steps", "20"], capture_output=True, text=True, timeout=600,
                          env={**os.environ, "PYTHONPATH": str(REPO)})
    assert proc.returncode == 0, proc.stderr
    assert "step 20: loss" in proc.stdout
    assert submissions_main(["validate", str(folder)]) == 0
    out = capsys.readouterr().out
    assert f"ok   {TASK}: observe -> " in out and out.rstrip().endswith("valid")
