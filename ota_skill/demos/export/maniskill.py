"""The cached demos of a task as one ManiSkill trajectory file (HDF5 + JSON), checked against the cache.

Each cached successful demo is played again on an env of its own (as it was recorded: one env per seed,
`ota_skill.demos.collection`) through `ota_skill.evaluation.recording.RecordOTAEpisode`, from its seed, with its
keyframe actions: per waypoint one observe step (its demo viewpoint) and one act step (its gripper target). The
per-seed files are merged with ManiSkill's ``merge_trajectories`` into ``<out>/trajectory.<obs mode>.pd_joint_pos.
physx_cpu.h5`` + ``.json`` (ManiSkill's naming), one ``traj_<i>`` per demo, in seed order; the json's env
rebuilds its scene at every reset (`RECONFIGURATION_FREQ`). What ManiSkill's layout
holds: per env step t the action row (`ota_skill.sim.actions.FLAT_ACTION`, no NaN: the phase not acting holds its
values), and at t and t + 1 the env state (``env_states``, the OTA part ``ota`` with it) and the observation in the
obs mode asked for; success, fail, reward, terminated, truncated per step. What it cannot hold, and the project's
own demo files keep: the camera-sweep and arm-motion frames between env steps.

Before anything is put in place, `check_against_cache` reads the merged file back and compares it with the cache:
the action rows carry the demo's actions, every env state equals the cached keyframe state bit for bit, every
picture of the active camera the cached one, and the last step succeeded; any difference is an `ExportError` and
nothing is written. The json's ``env_kwargs`` leave out ``render_backend`` (the export renders on the CPU, as the
demos were recorded; ManiSkill falls back to it where there is no GPU).
"""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

import h5py
import numpy as np

from ota_skill.versions import task_version

from ..storage import DEFAULT_ROOT, DemoStore

DEFAULT_OBS_MODE = "rgb+depth"
"""What an export observes by default: the pictures a non-privileged submission sees (`submissions.contract`)."""
CONTROL_MODE, SIM_BACKEND = "pd_joint_pos", "physx_cpu"
"""The controller the executor drives and the backend the demos were recorded on (the file name says both)."""
RECONFIGURATION_FREQ = 1
"""The env the json names rebuilds its scene at every reset: PhysX keeps contact state across resets
(`ota_skill.demos.collection`), so ``replay_trajectory``, which replays every episode on one env, reached states up
to 1e-2 off from the third of 10 press_switch demos on (all still succeeding); rebuilt, each episode starts as on
the fresh env it was recorded on, and all 10 replay bit for bit."""


class ExportError(ValueError):
    """An export that cannot be made, or that differs from the cached demos; the message says which and why."""


def trajectory_path(out: Path | str, obs_mode: str = DEFAULT_OBS_MODE) -> Path:
    """Where an export of that obs mode puts its HDF5 file (the json beside it): ManiSkill's naming."""
    return Path(out) / f"trajectory.{obs_mode}.{CONTROL_MODE}.{SIM_BACKEND}.h5"


def cached_seeds(task: str, root: Path | str = DEFAULT_ROOT, episodes: int | None = None) -> tuple[DemoStore, list]:
    """The store of a task's demos at the current code version and its successful seeds (the first `episodes`);
    ExportError when there are none."""
    from ota_skill import tasks

    store = DemoStore(task, task_version(tasks.env_class(task)), root)
    seeds = store.successes()[:episodes]
    if not seeds:
        raise ExportError(f"no cached successful demos of {task} at code version {store.version} in {root}; record "
                          f"them first: python -m ota_skill.demos --task {task} --episodes 30 --out {root}")
    return store, seeds


def export_maniskill(task: str, out: Path | str, root: Path | str = DEFAULT_ROOT, episodes: int | None = None,
                     obs_mode: str = DEFAULT_OBS_MODE, quiet: bool = True) -> Path:
    """Export the cached successful demos of a task (the first `episodes`) as one ManiSkill trajectory file in
    `out` (created; its trajectory files must not exist yet); returns the HDF5 path."""
    store, seeds = cached_seeds(task, root, episodes)
    target = trajectory_path(out, obs_mode)
    if target.exists() or target.with_suffix(".json").exists():
        raise ExportError(f"{target} exists; export into another folder or remove it")
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent, prefix=".export.") as tmp:
        parts, order = [], None
        for seed in seeds:
            path, order = _record(task, store, seed, Path(tmp), obs_mode)
            parts.append(path)
            if not quiet:
                print(f"{task} seed {seed}: replayed", flush=True)
        merged = Path(tmp) / target.name
        _merge(merged, parts)
        check_against_cache(merged, store, seeds, order)
        shutil.move(merged.with_suffix(".json"), target.with_suffix(".json"))
        shutil.move(merged, target)
    return target


def _record(task: str, store: DemoStore, seed: int, folder: Path, obs_mode: str) -> tuple[Path, dict]:
    """One cached demo played again on a fresh env through RecordOTAEpisode; its file and the env's state-dict
    key order (what `check_against_cache` flattens the stored states in)."""
    from ota_skill import tasks
    from ota_skill.evaluation.recording import record_with_maniskill

    demo = store.read(seed)
    env = tasks.make(task, render_backend="cpu", obs_mode=obs_mode, reconfiguration_freq=RECONFIGURATION_FREQ)
    rec = record_with_maniskill(env, str(folder), trajectory_name=f"seed_{seed}", save_trajectory=True,
                                save_video=False, source_type="scripted demo",
                                source_desc=f"ota_skill.demos scripted demos of {task} (code version "
                                            f"{store.version}): one observe step and one act step per waypoint")
    try:
        rec.reset(seed=seed)
        for view, pose in zip(demo.view_actions, demo.pose_actions):
            rec.step({"view": np.asarray(view)[None]})
            rec.step({"pose": np.asarray(pose)[None]})
        order = _keys(env.unwrapped.get_state_dict())
    finally:
        rec.close()  # writes the files and closes the env
    return folder / f"seed_{seed}.h5", order


def _keys(d: dict) -> dict:
    """The nested key order of a dict (leaves None)."""
    return {k: _keys(v) if isinstance(v, dict) else None for k, v in d.items()}


def _merge(merged: Path, parts: list[Path]) -> None:
    """ManiSkill's merge of the per-seed files (episode ids 0..n-1 in seed order), ``render_backend`` left out."""
    from mani_skill.trajectory.merge_trajectory import merge_trajectories
    from mani_skill.utils.logging_utils import logger

    level = logger.level
    logger.setLevel("WARNING")  # not a line per merged file
    try:
        merge_trajectories(str(merged), [str(p) for p in parts])
    finally:
        logger.setLevel(level)
    meta_path = merged.with_suffix(".json")
    meta = json.loads(meta_path.read_text())
    meta["env_info"]["env_kwargs"].pop("render_backend", None)
    meta_path.write_text(json.dumps(meta, indent=2))


def _flat(group: h5py.Group, order: dict) -> np.ndarray:
    """A stored state-dict group as (T, D) rows, flattened in the env's key order (as `env.get_state` does)."""
    return np.concatenate([_flat(group[k], sub) if sub is not None else group[k][()].reshape(len(group[k]), -1)
                           for k, sub in order.items()], axis=-1)


def check_against_cache(path: Path, store: DemoStore, seeds: list[int], order: dict) -> None:
    """ExportError unless the trajectory file at `path` holds the cached demos of `seeds`, in order: finite action
    rows carrying their actions, env states and active-camera pictures equal to the cached keyframes', success."""
    from ota_skill.sim.actions import FLAT_POSE, FLAT_VIEW

    episodes = json.loads(path.with_suffix(".json").read_text())["episodes"]
    if [e["episode_seed"] for e in episodes] != list(seeds):
        raise ExportError(f"{path}: episodes of seeds {[e['episode_seed'] for e in episodes]}, expected {seeds}")
    with h5py.File(path, "r") as f:
        for episode, seed in zip(episodes, seeds):
            demo, traj = store.read(seed), f[f"traj_{episode['episode_id']}"]
            where = f"{store.task} seed {seed}"
            keyframes = [demo.frames[0]] + [fr for fr in demo.frames if fr.keyframe]
            actions = traj["actions"][()]
            if actions.shape != (2 * len(demo.pose_actions), 10) or not np.isfinite(actions).all():
                raise ExportError(f"{where}: action rows of shape {actions.shape} (finite: "
                                  f"{bool(np.isfinite(actions).all())}); expected {2 * len(demo.pose_actions)} "
                                  f"finite rows of 10")
            if not (np.array_equal(actions[0::2, FLAT_VIEW], np.stack(demo.view_actions))
                    and np.array_equal(actions[1::2, FLAT_POSE], np.stack(demo.pose_actions))):
                raise ExportError(f"{where}: the action rows do not carry the demo's actions")
            states = _flat(traj["env_states"], order)
            cached = np.stack([fr.state for fr in keyframes])
            if states.shape != cached.shape or not np.array_equal(states, cached):
                raise ExportError(f"{where}: env states differ from the cached keyframes' "
                                  f"({_difference(states, cached)}); the cache may be stale: re-record it "
                                  f"(python -m ota_skill.demos --force)")
            if "sensor_data" in traj["obs"]:
                rgb = traj["obs/sensor_data/active/rgb"][()]
                if not np.array_equal(rgb, np.stack([fr.rgb for fr in keyframes])):
                    raise ExportError(f"{where}: the active camera's pictures differ from the cached keyframes'")
            if not bool(traj["success"][-1]):
                raise ExportError(f"{where}: the replayed demo did not succeed at its last step")


def _difference(a: np.ndarray, b: np.ndarray) -> str:
    """How two state arrays differ, in words."""
    if a.shape != b.shape:
        return f"shapes {a.shape} and {b.shape}"
    t, d = np.unravel_index(np.abs(a - b).argmax(), a.shape)
    return f"by up to {np.abs(a - b).max():.3g}, largest at step {int(t)}, column {int(d)}"
