"""The evaluation protocol: every method meets the same initial scenes and yields EpisodeRecords.

Protocol (paper Sec. V): at most ``MAX_STEPS`` observe+act steps per episode, variation 0;
evaluation seeds are disjoint from the demo seeds (0..) and fixed per seed index, so every
method sees the same scenes: episode e of seed index s uses env seed
``EVAL_SEED_BASE + 1000 * s + e``. An episode ends in success, in an execution failure (an
invalid action: the executor's ``ik_failed`` / ``out_of_workspace``) or in a timeout; a
``not_reached`` step (a motion blocked by contact) is recorded and the episode goes on.

A policy needs only the environment interface (``Policy``): ``observe`` returns a viewpoint
(N, 2) for the observe phase (active methods), ``act`` a gripper target (N, 8). A trained run's
targets are clipped into the env's action space (the workspace box, a unit quaternion, gripper in
[0, 1]); a submission's outputs are checked first (`ota_skill.submissions.contract`: wrong shapes,
non-finite or out-of-range values raise `SubmissionError`), so the clip changes nothing for them.

Per act step the evaluator records whether the step interacted (a task body or joint moved
by more than the env's ``INTERACTION_THRESHOLD``) and, for active methods, the ROI occupancy
entropy (the 0.25 m cube around the step's gripper target, as the authors' evaluation ROI =
NBP action) seen before the NBV move, after it, and from the episode's initial viewpoint on
the current scene: the inputs of ASSIG and AIIG. It also records the gripper target sent, the
tool's position and rotation error to it after the act, the reward, the demo waypoint the
episode goes for and its task object, and that object's visibility in the view acted on
(`ota_skill.visibility`); none of these measurements changes what the policy observes.

``python -m ota_skill.evaluate --run <run dir> | --submission <folder> --task <name>`` runs the
protocol on one trained run or submission, prints its metrics and can write its per-episode
records (``--records``) and one video per episode (``--video``, `ota_skill.video`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import torch
from mani_skill.utils.structs.pose import Pose

from ota_skill import tasks
from ota_skill.metrics import EpisodeRecord
from ota_skill.sim import ActiveCameraEnv, Status
from ota_skill.sim.executor import flip_about_tool_axis, rotation_error
from ota_skill.visibility import DemoProgress, visible_share
from ota_skill.vision import ROI_SIZE, view_roi_entropy
from ota_skill.vision.occupancy import OccupancyConfig

if TYPE_CHECKING:
    from ota_skill.video import EpisodeVideo

EVAL_SEED_BASE = 10_000
"""First evaluation seed; demos use seeds from 0, far below."""
MEASURE_OCCUPANCY = OccupancyConfig()
"""Occupancy of the entropy measurements (ASSIG / AIIG / VOR): the released code's (2 cm voxels, every pixel,
128 samples per ray). Coarser settings leave free voxels between rays unseen, which biases against far cameras."""
STATUS_NAMES = {s: s.name.lower() for s in Status}
"""Executor status code -> metrics name (`metrics.EXECUTOR_STATUSES`)."""


class Policy(Protocol):
    """What a method or a submission implements to be evaluated."""

    camera_set: str
    """The env camera set it observes (``active`` for the observe-then-act methods)."""

    def reset(self) -> None:
        """Start a new episode."""

    def observe(self, obs: dict) -> torch.Tensor:
        """Next viewpoint (N, 2) (theta, phi) rad, world frame; only called with the active camera."""

    def act(self, obs: dict) -> torch.Tensor:
        """Gripper target (N, 8) [xyz, wxyz, gripper_open], world frame."""


def eval_seeds(seed_index: int, episodes: int) -> list[int]:
    """Environment seeds of one seed index's evaluation episodes."""
    if seed_index < 0 or episodes < 1:
        raise ValueError(f"seed_index must be >= 0 and episodes >= 1, got {seed_index}, {episodes}")
    return [EVAL_SEED_BASE + 1000 * seed_index + e for e in range(episodes)]


def clip_pose(env: ActiveCameraEnv, pose: torch.Tensor) -> torch.Tensor:
    """A policy's gripper target clipped into the env's act space (NaN stays NaN and is rejected by the env)."""
    box = env.single_action_space["pose"]
    lo, hi = torch.as_tensor(box.low, device=pose.device), torch.as_tensor(box.high, device=pose.device)
    pose = torch.maximum(torch.minimum(pose.to(torch.float32), hi), lo)
    quat = pose[:, 3:7]
    return torch.cat([pose[:, :3], quat / quat.norm(dim=-1, keepdim=True).clamp(min=1e-6), pose[:, 7:]], -1)


def roi_entropy_of(env: ActiveCameraEnv, obs: dict, centre: torch.Tensor, camera: str = "active") -> float:
    """Mean binary entropy (bits) of the ROI cube (``ROI_SIZE``) around centre (1, 3) seen by one camera in obs."""
    bounds = torch.tensor(env.SCENE_BOUNDS) + torch.tensor(env.grid.centre).repeat(2)
    lo, hi = bounds[:3] + ROI_SIZE / 2, bounds[3:] - ROI_SIZE / 2
    centre = torch.maximum(torch.minimum(centre.cpu(), hi), lo)
    cam, par = obs["sensor_data"][camera], obs["sensor_param"][camera]
    return float(view_roi_entropy(cam["depth"].cpu(), par["intrinsic_cv"].cpu(), par["extrinsic_cv"].cpu(),
                                  bounds, centre.float(), MEASURE_OCCUPANCY, ROI_SIZE)[0])


def tool_errors(env: ActiveCameraEnv, pose: torch.Tensor) -> tuple[float, float]:
    """Distance (m) and angle (rad) from the tool to a gripper target (1, 8); the angle to the nearer of the
    target and its symmetric twin (turned by pi about the tool axis), as the executor's reached test."""
    tcp, target = env.agent.tcp.pose, Pose.create_from_pq(pose[:, :3], pose[:, 3:7])
    angle = torch.minimum(rotation_error(tcp.q, target.q), rotation_error(tcp.q, flip_about_tool_axis(target).q))
    return float((tcp.p - target.p).norm(dim=-1)[0]), float(angle[0])


def measures_visibility(env: ActiveCameraEnv, obs: dict) -> bool:
    """Whether the target's visibility can be measured: CPU simulation, segmentation in the observations (the
    envs' default observation mode; `ota_skill.visibility`)."""
    return not env.gpu_sim_enabled and all("segmentation" in obs["sensor_data"][c] for c in env.camera_names)


def run_episode(env, policy: Policy, seed: int, video: "EpisodeVideo | None" = None) -> EpisodeRecord:
    """One evaluation episode of a policy on a (num_envs = 1) environment; `video` records it when given."""
    base: ActiveCameraEnv = env.unwrapped
    obs, _ = env.reset(seed=seed)
    policy.reset()
    initial_view = base.viewpoint.clone()
    progress = DemoProgress(base)
    steps: dict[str, list] = {k: [] for k in ("statuses", "interacted", "entropy_before", "entropy_after",
                                              "entropy_initial", "viewpoints", "targets", "position_errors",
                                              "rotation_errors", "rewards", "waypoints", "target_objects",
                                              "visibility")}
    if video is not None:
        video.start(base, seed)
    end = "timeout"
    for t in range(base.MAX_STEPS):
        obs_before = obs
        if base.observe_enabled:
            view = base.grid.clip(torch.as_tensor(policy.observe(obs), dtype=torch.float32).reshape(1, 2))
            obs, *_ = env.step({"view": view})
            steps["viewpoints"].append(tuple(view[0].tolist()))
            if video is not None:
                video.frame(t, "observe", progress.waypoint)
        pose = clip_pose(base, torch.as_tensor(policy.act(obs)).reshape(1, 8))
        if base.observe_enabled:
            centre = pose[:, :3]
            steps["entropy_before"].append(roi_entropy_of(base, obs_before, centre))
            steps["entropy_after"].append(roi_entropy_of(base, obs, centre))
            current = base.viewpoint.clone()
            base.set_viewpoint(initial_view)
            steps["entropy_initial"].append(roi_entropy_of(base, base.get_obs(), centre))
            base.set_viewpoint(current)
        steps["waypoints"].append(progress.waypoint)
        steps["target_objects"].append(progress.target.name)
        if measures_visibility(base, obs):
            steps["visibility"].append(visible_share(base, obs, progress.target))
        if video is not None:
            video.moving(t, progress.waypoint)
        obs, reward, terminated, truncated, info = env.step({"pose": pose})
        status = STATUS_NAMES[Status(int(info["execution_status"][0]))]
        position_error, rotation_error_ = tool_errors(base, pose)
        progress.update(base.agent.tcp.pose.p[0])
        steps["statuses"].append(status)
        steps["interacted"].append(bool(info["interacted"][0]))
        steps["targets"].append(tuple(pose[0].tolist()))
        steps["position_errors"].append(position_error)
        steps["rotation_errors"].append(rotation_error_)
        steps["rewards"].append(float(reward[0]))
        if video is not None:
            video.frame(t, "act", status)
        if bool(info["success"][0]):
            end = "success"
            break
        if bool(info["fail"][0]):
            end = "execution_failure"
            break
        if bool(truncated[0]):
            break
    if video is not None:
        video.finish(end)
    return EpisodeRecord(success=end == "success", length=len(steps["statuses"]), end=end, env_seed=seed,
                         initial_viewpoint=tuple(initial_view[0].tolist()) if base.observe_enabled else (), **steps)


def evaluate(policy: Policy, task: str, seed_index: int, episodes: int, env=None,
             video_dir: str | Path | None = None) -> list[EpisodeRecord]:
    """Evaluate a policy on a task's fixed evaluation seeds; builds the env from policy.camera_set if not given.

    With `video_dir`, episode e is also written to ``<video_dir>/episode<e>_seed<env seed>.mp4`` (`video.EpisodeVideo`).
    """
    own = env is None
    if own:
        env = tasks.make(task, camera_set=policy.camera_set, render_backend="cpu")
    try:
        records = []
        for e, seed in enumerate(eval_seeds(seed_index, episodes)):
            video = None
            if video_dir is not None:
                from ota_skill.video import EpisodeVideo
                video = EpisodeVideo(Path(video_dir) / f"episode{e:03d}_seed{seed}.mp4", task)
            records.append(run_episode(env, policy, seed, video))
        return records
    finally:
        if own:
            env.close()


def main(argv: list[str] | None = None) -> int:
    """`python -m ota_skill.evaluate`: the protocol on one trained run or submission; prints its metrics."""
    from ota_skill import episodes as episode_files
    from ota_skill.metrics import LOOKING, METRICS, summarise
    p = argparse.ArgumentParser(prog="python -m ota_skill.evaluate", description=main.__doc__)
    source = p.add_mutually_exclusive_group(required=True)
    source.add_argument("--run", type=Path, help="a trained run directory (runs/<profile>/<task>/<method>/seed<k>)")
    source.add_argument("--submission", type=Path, help="a submission folder (leaderboard/submissions/<name>)")
    p.add_argument("--task", help="task name (a run directory knows its own)")
    p.add_argument("--seed-index", type=int, default=0, help="evaluation seed index (default 0; eval_seeds)")
    p.add_argument("--episodes", type=int, default=10, help="episodes (default 10)")
    p.add_argument("--video", type=Path, metavar="DIR", help="write one mp4 per episode into DIR")
    p.add_argument("--records", type=Path, metavar="JSONL", help="write the per-episode records to JSONL")
    args = p.parse_args(argv)
    if args.episodes < 1 or args.seed_index < 0:
        p.error("--episodes must be >= 1 and --seed-index >= 0")
    env = None
    if args.run is not None:
        import json

        from ota_skill.train import load_policy
        if not (args.run / "config.json").is_file():
            p.error(f"{args.run}: no config.json; pass a run directory that ota_skill.train wrote")
        task = json.loads((args.run / "config.json").read_text())["task"]
        if args.task not in (None, task):
            p.error(f"{args.run} was trained on {task}, not {args.task}")
        policy, name = load_policy(args.run), json.loads((args.run / "config.json").read_text())["method"]
    else:
        from ota_skill.submissions import SubmissionError, build_policy, read_manifest
        try:
            sub = read_manifest(args.submission)
            task = args.task or (sub.tasks[0] if len(sub.tasks) == 1 else None)
            if task is None:
                p.error(f"--task: the submission declares {list(sub.tasks)}; say which")
            policy, name = build_policy(sub, task), sub.name
        except SubmissionError as e:
            print(f"evaluate: {e}", file=sys.stderr)
            return 2
        env = tasks.make(task, camera_set=sub.camera_set, render_backend="cpu")
        if sub.privileged:
            policy.bind(env)
    try:
        records = evaluate(policy, task, args.seed_index, args.episodes, env=env, video_dir=args.video)
    finally:
        if env is not None:
            env.close()
    summary = summarise(records)
    print(f"{name} on {task}, seed index {args.seed_index}, {args.episodes} episodes:")
    for m in METRICS + LOOKING:
        print(f"  {m:18s} {summary[m]:.4g}")
    if args.records is not None:
        episode_files.write_records(args.records, records, method=name, task=task, seed=args.seed_index,
                                    submission=args.submission is not None, camera_set=policy.camera_set)
        print(f"wrote {args.records}")
    if args.video is not None:
        print(f"wrote {args.episodes} videos into {args.video}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
