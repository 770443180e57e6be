"""The evaluation protocol: every method meets the same initial scenes and yields EpisodeRecords.

Protocol (paper Sec. V): at most ``MAX_STEPS`` observe+act steps per episode, variation 0;
evaluation seeds are disjoint from the demo seeds (0..) and fixed per seed index, so every
method sees the same scenes: episode e of seed index s uses env seed
``EVAL_SEED_BASE + 1000 * s + e``. An episode ends in success, in an execution failure (an
invalid action: the executor's ``ik_failed`` / ``out_of_workspace``) or in a timeout; a
``not_reached`` step (a motion blocked by contact) is recorded and the episode goes on.

A policy needs only the environment interface (``Policy``): ``observe`` returns a viewpoint
(N, 2) for the observe phase (active methods), ``act`` a gripper target (N, 8). Targets are
clipped into the env's action space (the workspace box, a unit quaternion, gripper in [0, 1]).

Per act step the evaluator records whether the step interacted (a task body or joint moved
by more than the env's ``INTERACTION_THRESHOLD``) and, for active methods, the ROI occupancy
entropy (the 0.25 m cube around the step's gripper target, as the authors' evaluation ROI =
NBP action) seen before the NBV move, after it, and from the episode's initial viewpoint on
the current scene: the inputs of ASSIG and AIIG.
"""

from __future__ import annotations

from typing import Protocol

import torch

from ota_skill import tasks
from ota_skill.metrics import EpisodeRecord
from ota_skill.sim import ActiveCameraEnv, Status
from ota_skill.vision import ROI_SIZE, view_roi_entropy
from ota_skill.vision.occupancy import OccupancyConfig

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


def run_episode(env, policy: Policy, seed: int) -> EpisodeRecord:
    """One evaluation episode of a policy on a (num_envs = 1) environment."""
    base: ActiveCameraEnv = env.unwrapped
    obs, _ = env.reset(seed=seed)
    policy.reset()
    initial_view = base.viewpoint.clone()
    statuses, interacted, before, after, initial, views = [], [], [], [], [], []
    end = "timeout"
    for _ in range(base.MAX_STEPS):
        obs_before = obs
        if base.observe_enabled:
            view = base.grid.clip(torch.as_tensor(policy.observe(obs), dtype=torch.float32).reshape(1, 2))
            obs, *_ = env.step({"view": view})
            views.append(tuple(view[0].tolist()))
        pose = clip_pose(base, torch.as_tensor(policy.act(obs)).reshape(1, 8))
        if base.observe_enabled:
            centre = pose[:, :3]
            before.append(roi_entropy_of(base, obs_before, centre))
            after.append(roi_entropy_of(base, obs, centre))
            current = base.viewpoint.clone()
            base.set_viewpoint(initial_view)
            initial.append(roi_entropy_of(base, base.get_obs(), centre))
            base.set_viewpoint(current)
        obs, _, terminated, truncated, info = env.step({"pose": pose})
        statuses.append(STATUS_NAMES[Status(int(info["execution_status"][0]))])
        interacted.append(bool(info["interacted"][0]))
        if bool(info["success"][0]):
            end = "success"
            break
        if bool(info["fail"][0]):
            end = "execution_failure"
            break
        if bool(truncated[0]):
            break
    return EpisodeRecord(success=end == "success", length=len(statuses), end=end, statuses=statuses,
                         interacted=interacted, entropy_before=before, entropy_after=after,
                         entropy_initial=initial, viewpoints=views)


def evaluate(policy: Policy, task: str, seed_index: int, episodes: int, env=None) -> list[EpisodeRecord]:
    """Evaluate a policy on a task's fixed evaluation seeds; builds the env from policy.camera_set if not given."""
    own = env is None
    if own:
        env = tasks.make(task, camera_set=policy.camera_set, render_backend="cpu")
    try:
        return [run_episode(env, policy, s) for s in eval_seeds(seed_index, episodes)]
    finally:
        if own:
            env.close()
