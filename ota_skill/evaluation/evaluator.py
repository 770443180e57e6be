"""The evaluator: the evaluation protocol run on a policy; every method meets the same initial scenes and yields
EpisodeRecords.

Protocol (paper Sec. V; its fixed terms in `ota_skill.protocol`): at most ``MAX_STEPS`` observe+act steps per
episode, variation 0, the evaluation seeds of `eval_seeds` (disjoint from the demo seeds, fixed per seed index,
so every method sees the same scenes). An episode ends in success, in an execution failure (an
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
(`ota_skill.evaluation.visibility`); none of these measurements changes what the policy observes.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import torch
from mani_skill.utils.structs.pose import Pose

from ota_skill import tasks
from ota_skill.evaluation.metrics import EpisodeRecord
from ota_skill.evaluation.visibility import DemoProgress, visible_share
from ota_skill.protocol import eval_seeds
from ota_skill.sim import ActiveCameraEnv, Status, reset_envs
from ota_skill.sim.executor import flip_about_tool_axis, rotation_error
from ota_skill.vision import ROI_SIZE, view_roi_entropy
from ota_skill.vision.occupancy import OccupancyConfig

if TYPE_CHECKING:
    from ota_skill.evaluation.videos import EpisodeVideo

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


def clip_pose(env: ActiveCameraEnv, pose: torch.Tensor) -> torch.Tensor:
    """A policy's gripper target clipped into the env's act space (NaN stays NaN and is rejected by the env)."""
    box = env.single_action_space["pose"]
    lo, hi = torch.as_tensor(box.low, device=pose.device), torch.as_tensor(box.high, device=pose.device)
    pose = torch.maximum(torch.minimum(pose.to(torch.float32), hi), lo)
    quat = pose[:, 3:7]
    return torch.cat([pose[:, :3], quat / quat.norm(dim=-1, keepdim=True).clamp(min=1e-6), pose[:, 7:]], -1)


def roi_entropy_of(env: ActiveCameraEnv, obs: dict, centre: torch.Tensor, camera: str = "active",
                   env_index: int = 0) -> float:
    """Mean binary entropy (bits) of the ROI cube (``ROI_SIZE``) around centre (1, 3) seen by one camera of env
    `env_index` in obs."""
    bounds = torch.tensor(env.SCENE_BOUNDS) + torch.tensor(env.grid.centre).repeat(2)
    lo, hi = bounds[:3] + ROI_SIZE / 2, bounds[3:] - ROI_SIZE / 2
    centre = torch.maximum(torch.minimum(centre.cpu(), hi), lo)
    cam, par = obs["sensor_data"][camera], obs["sensor_param"][camera]
    one = slice(env_index, env_index + 1)
    return float(view_roi_entropy(cam["depth"][one].cpu(), par["intrinsic_cv"][one].cpu(),
                                  par["extrinsic_cv"][one].cpu(), bounds, centre.float(), MEASURE_OCCUPANCY,
                                  ROI_SIZE)[0])


def depth_picture(base: ActiveCameraEnv, camera: str = "active") -> dict:
    """One camera's depth and parameters, rendered now: the same picture as `get_obs` gives, without the other
    textures and sensors (what a measurement needs, a fraction of an observation's cost)."""
    for obj in base._hidden_objects:  # as ManiSkill's sensor observation
        obj.hide_visual()
    base.scene.update_render(update_sensors=True, update_human_render_cameras=False)
    sensor = base.scene.sensors[camera]
    sensor.capture()
    params = {k: v.clone() for k, v in sensor.get_params().items()}
    return {"sensor_data": {camera: sensor.get_obs(rgb=False, depth=True, position=False, segmentation=False)},
            "sensor_param": {camera: params}}


def tool_errors(env: ActiveCameraEnv, pose: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Distance (m) and angle (rad) (N,) from each env's tool to its gripper target (N, 8); the angle to the
    nearer of the target and its symmetric twin (turned by pi about the tool axis), as the executor's reached test."""
    tcp, target = env.agent.tcp.pose, Pose.create_from_pq(pose[:, :3], pose[:, 3:7])
    angle = torch.minimum(rotation_error(tcp.q, target.q), rotation_error(tcp.q, flip_about_tool_axis(target).q))
    return (tcp.p - target.p).norm(dim=-1), angle


def measures_visibility(env: ActiveCameraEnv, obs: dict) -> bool:
    """Whether the target's visibility can be measured: CPU simulation, segmentation in the observations (the
    envs' default observation mode; `ota_skill.evaluation.visibility`)."""
    return not env.gpu_sim_enabled and all("segmentation" in obs["sensor_data"][c] for c in env.camera_names)


STEP_FIELDS = ("statuses", "interacted", "entropy_before", "entropy_after", "entropy_initial", "viewpoints", "targets",
               "position_errors", "rotation_errors", "rewards", "waypoints", "target_objects", "visibility")
"""The per-step lists of an `EpisodeRecord`."""


class EpisodeInProgress:
    """What one env's running episode has recorded so far: its seed, reset view, demo progress and step lists."""

    def __init__(self, base: ActiveCameraEnv, env_index: int, episode: int, seed: int,
                 video: EpisodeVideo | None = None):
        self.env_index, self.episode, self.seed, self.video = env_index, episode, seed, video
        self.initial_view = base.viewpoint[env_index:env_index + 1].clone()
        self.initial_viewpoint = tuple(self.initial_view[0].tolist()) if base.observe_enabled else ()
        """The record's `initial_viewpoint`: the reset view with an active camera, else empty."""
        self.progress = DemoProgress(base, env_index)
        self.steps: dict[str, list] = {k: [] for k in STEP_FIELDS}
        self.end: str | None = None
        """How the episode ended (`metrics.ENDS`); None while it runs."""
        if video is not None:
            video.start(base, seed)

    def record(self) -> EpisodeRecord:
        """The finished episode's record."""
        if self.video is not None:
            self.video.finish(self.end)
        return EpisodeRecord(success=self.end == "success", length=len(self.steps["statuses"]), end=self.end,
                             env_seed=self.seed, initial_viewpoint=self.initial_viewpoint, **self.steps)


def run_episodes(env, policy: Policy, seeds: list[int], videos: list | None = None,
                 on_episode: Callable[[EpisodeRecord], None] | None = None) -> list[EpisodeRecord]:
    """Evaluation episodes of `seeds` on an env of N parallel envs, N at a time; returns their records in order.

    Every env steps together (one observe step, then one act step); an env whose episode ends takes the next
    seed with ManiSkill's partial reset (the others go on), and once the seeds run out it idles until the
    last episode ends. At N = 1 this is the episode-by-episode loop. `videos` (one `EpisodeVideo` or None per
    seed) needs N = 1. A policy sees a batch of N observations and answers for all N; `reset` is called after
    every reset, also a partial one, so a policy that keeps per-episode state must keep it per env.
    `on_episode(record)` is called as each episode ends (a progress bar), in the order they end.
    """
    base: ActiveCameraEnv = env.unwrapped
    n = base.num_envs
    if videos is not None and n != 1:
        raise ValueError(f"episode videos need num_envs = 1, the env has {n}")
    queue = list(enumerate(seeds))
    running: list[EpisodeInProgress | None] = [None] * n
    env_seeds = [seeds[k % len(seeds)] for k in range(n)]
    records: dict[int, EpisodeRecord] = {}

    def start(idx: list[int]):
        """Reset the envs of `idx` that get one of the seeds left (all of them on the first call)."""
        taken = {i: queue.pop(0) for i in idx[:len(queue)]}
        for i, (_, seed) in taken.items():
            env_seeds[i] = seed
        obs, _ = reset_envs(env, env_seeds, list(taken))
        policy.reset()
        for i, (e, seed) in taken.items():
            running[i] = EpisodeInProgress(base, i, e, seed, videos[e] if videos is not None else None)
        return obs

    obs = start(list(range(n)))
    while any(r is not None for r in running):
        obs = _step_all(env, policy, obs, running)
        ended = [i for i, r in enumerate(running) if r is not None and r.end is not None]
        for i in ended:
            records[running[i].episode] = running[i].record()
            if on_episode is not None:
                on_episode(records[running[i].episode])
            running[i] = None
        if ended and queue:
            obs = start(ended)
    return [records[e] for e in range(len(seeds))]


def _step_all(env, policy: Policy, obs: dict, running: list[EpisodeInProgress | None]) -> dict:
    """One observe step (active camera) and one act step of every env; records the running episodes' steps."""
    base: ActiveCameraEnv = env.unwrapped
    n, live = base.num_envs, [r for r in running if r is not None]
    t = {r.env_index: len(r.steps["statuses"]) for r in live}
    obs_before = obs
    if base.observe_enabled:
        view = base.grid.clip(torch.as_tensor(policy.observe(obs), dtype=torch.float32).reshape(n, 2))
        obs, *_ = env.step({"view": view})
        for r in live:
            r.steps["viewpoints"].append(tuple(view[r.env_index].tolist()))
            if r.video is not None:
                r.video.frame(t[r.env_index], "observe", r.progress.waypoint)
    pose = clip_pose(base, torch.as_tensor(policy.act(obs)).reshape(n, 8))
    if base.observe_enabled:
        current = base.viewpoint.clone()
        for r in live:
            centre = pose[r.env_index:r.env_index + 1, :3]
            r.steps["entropy_before"].append(roi_entropy_of(base, obs_before, centre, env_index=r.env_index))
            r.steps["entropy_after"].append(roi_entropy_of(base, obs, centre, env_index=r.env_index))
        initial = current.clone()
        for r in live:
            initial[r.env_index] = r.initial_view[0]
        base.set_viewpoint(initial)
        obs_initial = depth_picture(base)
        for r in live:
            centre = pose[r.env_index:r.env_index + 1, :3]
            r.steps["entropy_initial"].append(roi_entropy_of(base, obs_initial, centre, env_index=r.env_index))
        base.set_viewpoint(current)
    for r in live:
        r.steps["waypoints"].append(r.progress.waypoint)
        r.steps["target_objects"].append(r.progress.target.name)
    if measures_visibility(base, obs):  # CPU simulation: num_envs = 1
        for r in live:
            r.steps["visibility"].append(visible_share(base, obs, r.progress.target))
    for r in live:
        if r.video is not None:
            r.video.moving(t[r.env_index], r.progress.waypoint)
    obs, reward, terminated, truncated, info = env.step({"pose": pose})
    position_error, rotation_error_ = tool_errors(base, pose)
    for r in live:
        i = r.env_index
        status = STATUS_NAMES[Status(int(info["execution_status"][i]))]
        r.progress.update(base.agent.tcp.pose.p[i])
        r.steps["statuses"].append(status)
        r.steps["interacted"].append(bool(info["interacted"][i]))
        r.steps["targets"].append(tuple(pose[i].tolist()))
        r.steps["position_errors"].append(float(position_error[i]))
        r.steps["rotation_errors"].append(float(rotation_error_[i]))
        r.steps["rewards"].append(float(reward[i]))
        if r.video is not None:
            r.video.frame(t[i], "act", status)
        if bool(info["success"][i]):
            r.end = "success"
        elif bool(info["fail"][i]):
            r.end = "execution_failure"
        elif bool(truncated[i]) or len(r.steps["statuses"]) >= base.MAX_STEPS:
            r.end = "timeout"
    return obs


def run_episode(env, policy: Policy, seed: int, video: EpisodeVideo | None = None) -> EpisodeRecord:
    """One evaluation episode of a policy on a (num_envs = 1) environment; `video` records it when given."""
    return run_episodes(env, policy, [seed], [video] if video is not None else None)[0]


def evaluate(policy: Policy, task: str, seed_index: int, episodes: int, env=None,
             video_dir: str | Path | None = None, num_envs: int = 1,
             on_episode: Callable[[EpisodeRecord], None] | None = None) -> list[EpisodeRecord]:
    """Evaluate a policy on a task's fixed evaluation seeds, `num_envs` at a time (`run_episodes`; more than one
    needs the GPU simulation); builds the env from policy.camera_set if not given.

    With `video_dir` (num_envs = 1), episode e is also written to ``<video_dir>/episode<e>_seed<env seed>.mp4``
    (`video.EpisodeVideo`). `on_episode` as in `run_episodes`.
    """
    if num_envs < 1:
        raise ValueError(f"num_envs must be >= 1, got {num_envs}")
    own = env is None
    if own:
        backend = {} if torch.cuda.is_available() else {"render_backend": "cpu"}
        if num_envs > 1:
            backend["sim_backend"] = "physx_cuda"
        env = tasks.make(task, camera_set=policy.camera_set, num_envs=num_envs, **backend)
    try:
        seeds = eval_seeds(seed_index, episodes)
        videos = None
        if video_dir is not None:
            from ota_skill.evaluation.videos import EpisodeVideo
            videos = [EpisodeVideo(Path(video_dir) / f"episode{e:03d}_seed{seed}.mp4", task)
                      for e, seed in enumerate(seeds)]
        return run_episodes(env, policy, seeds, videos, on_episode)
    finally:
        if own:
            env.close()
