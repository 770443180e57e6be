"""Viewpoint-aware demo augmentation (paper Sec. IV-C, Eq. 3-4; docs/method.md sections 7 and 10).

A recorded demo (`ota_skill.demos.record`) has, for each waypoint j, a camera sweep (stage
`viewpoint`, non-keyframes), the viewpoint keyframe k_v[j] where the camera arrived, the motion
frames (stage `motion`, every 10 control steps while the arm moved) and the waypoint keyframe
k_p[j] after the arm moved. The frame before waypoint j's sweep is pre_j = 0 (the initial frame)
for j = 0 and k_p[j-1] after.

* **Raw transitions T** (paper Eq. 3), one per waypoint: NBV from pre_j, post-NBV view k_v[j],
  NBP acts to waypoint j, next frame k_p[j].
* **Augmented transitions T_a** (paper Eq. 4): the NBV start s is re-sampled among the frames
  pre_j .. k_v[j] whose index is a multiple of `every_n` (sweep frames included; pre_j always), and
  the post-NBV view v among the sweep frames after s whose index is a multiple of `every_n`, besides
  k_v[j]. The NBV viewpoint label is the camera of v (the view the move actually reached); the NBP
  action is still waypoint j's pose. (The released code takes its start states outside the camera
  sweeps and only the post-NBV view from them; here the sweep frames also serve as starts.)
* **Motion starts** (C2FARM's and the released `fill_replay`'s every-10th-frame start states): every
  motion frame m of waypoint j's motion is a start whose next keyframe is waypoint j, the camera
  staying where it is (s = v = m), for the active and the fixed cameras alike.
* **Chains.** As the released `fill_replay` (and C2FARM's), every start continues through all later
  waypoints: (s, v) of waypoint j is followed by the raw transitions of waypoints j+1 .. last, each
  with its own jitter, the last one terminal. So a later waypoint's transition is stored once per
  earlier start, and every chain ends in the rewarded one. With `tails` off, each distinct transition
  is stored once: the raw chain whole, every other start's transition alone, its chain cut (it
  bootstraps from the next waypoint's view, as a timeout does).

Per transition: ROI label = waypoint j's gripper position + uniform jitter of +-`roi_jitter` *
`crop_half_extent` per axis (released: 0.65 * 0.15 m; C2FARM 0.75), drawn from the caller's seeded
generator (with `MethodConfig.roi_label_jitter` off, the depth-0 layer's label is waypoint j's own position and
the jitter moves only the NBP's crop centre); NBP label = waypoint j's pose action; task reward
`TERMINAL_REWARD` and terminal at the last waypoint, else 0. `next_roi` is the ROI label of the next transition of
the chain (the NBP's next crop). The auxiliary rewards of a demo transition (`rewards`) take the true gripper
target as the ROI: r_e = E(start view) - E(post-NBV view), r_i = +0.02 when that ROI is non-empty in the post-NBV
view.

**Scene shift** (PerAct's and RVT's translation augmentation; off as released): with `shift` > 0 every augmented
chain is moved by its own uniform translation, points, tool position and labels alike (`DemoTransition.shift`,
applied in `demo_rows`), so the grids see each demo state at many offsets to their voxels. The raw keyframe
transitions (augmentation off) are never moved.

The recorder sweeps in 10 deg steps, so every sweep frame here is what the authors' every-10th
frame of a 1 deg sweep gives (their `demo_augmentation_every_n = 10`): `every_n = 1` matches it.
For fixed cameras (`sweeps=False`) a sweep frame shows the same scene as pre_j, so the starts are the
frames pre_j (their chains hold the raw transitions) and the motion frames. With augmentation off, one
chain from the first frame: the raw transitions T. `plan_transitions` only plans indices and labels
(pure); `demo_rows` turns a plan into the replay rows of a `Stack`, with the fixed cameras' pictures of the
stored states for fixed-camera methods (`demos.views`, rendered once per demo frame and cached).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import torch

from ota_skill.agents import rewards
from ota_skill.agents.methods import MAX_DEMO_SHIFT
from ota_skill.agents.qattention import PROPRIO_POSITION, TASK_REWARD
from ota_skill.demos.record import STAGES, DemoEpisode, Frame
from ota_skill.demos.views import DemoViews
from ota_skill.vision.occupancy import OccupancyConfig
from ota_skill.vision.voxels import NBP_CROP_HALF_EXTENT

TERMINAL_REWARD = 100.0
"""Task reward stored on the last demo transition (success; x0.01 in the update -> 1)."""
VIEWPOINT_STAGE = STAGES.index("viewpoint")
"""Stage index of camera-sweep frames and viewpoint keyframes."""
WAYPOINT_STAGE = STAGES.index("waypoint")
"""Stage index of the frames recorded after a waypoint was executed."""
MOTION_STAGE = STAGES.index("motion")
"""Stage index of the frames recorded while the arm moved to a waypoint."""


@dataclass(frozen=True)
class AugmentConfig:
    """How demo transitions are sampled."""

    enabled: bool = True
    """Viewpoint-aware augmentation T_a (ablation: False keeps the raw keyframe transitions T only)."""
    every_n: int = 1
    """Stride (frames) of the re-sampled NBV start frames and post-NBV sweep frames (1: every 10 deg sweep step)."""
    roi_jitter: float = 0.65
    """ROI label jitter as a fraction of `crop_half_extent` (released OTA 0.65, C2FARM 0.75)."""
    crop_half_extent: float = NBP_CROP_HALF_EXTENT
    """Half side of the NBP crop (m); the jitter range is roi_jitter times it."""
    sweeps: bool = True
    """Sweep frames are distinct observations (active camera); False for fixed cameras."""
    tails: bool = True
    """Every start's chain goes on through the later waypoints' raw transitions (released), or, False, it stops after
    its own transition, so each distinct transition is stored once (the cut chain bootstraps there)."""
    shift: float = 0.0
    """Largest translation per axis of an augmented chain's scene and labels (m): each chain is moved by its own
    U(-shift, shift)^3 (0: the recorded scene, no draw)."""

    def __post_init__(self):
        if self.every_n < 1:
            raise ValueError(f"every_n must be >= 1, got {self.every_n}")
        if not 0.0 <= self.roi_jitter < 1.0:
            raise ValueError(f"roi_jitter must lie in [0, 1), got {self.roi_jitter}")
        if not 0.0 <= self.shift <= MAX_DEMO_SHIFT:
            raise ValueError(f"shift must lie in [0, {MAX_DEMO_SHIFT}] m, got {self.shift}")


@dataclass(frozen=True)
class KeyframePair:
    """One waypoint's frames: pre (before its sweep), the sweep frames, k_v (camera arrived), the motion
    frames (the arm on its way), k_p (arm moved)."""

    waypoint: int
    pre: int
    sweep: tuple[int, ...]
    view: int
    pose: int
    motion: tuple[int, ...] = ()


@dataclass(frozen=True)
class DemoTransition:
    """One planned demo transition (both layers): frame indices and labels, world frame."""

    waypoint: int
    """Waypoint index j the NBP acts to."""
    start: int
    """Frame of the NBV observation o_t."""
    view_frame: int
    """Frame of the post-NBV observation o_t' (its camera is the NBV viewpoint label)."""
    next_frame: int
    """Frame after the arm moved, o_{t+1} (k_p[j]): the NBV's next observation."""
    next_view_frame: int
    """Frame of the NBP's next observation: the next raw transition's post-NBV view (k_p[j] when terminal)."""
    view_label: np.ndarray
    """NBV viewpoint label (2,) (theta, phi) rad: the camera of `view_frame`."""
    roi_label: np.ndarray
    """NBV ROI label (3,) m: waypoint j's gripper position + jitter."""
    pose_label: np.ndarray
    """NBP label (8,): waypoint j's pose action [xyz, wxyz, gripper_open]."""
    next_roi: np.ndarray
    """ROI label (3,) m of the chain's next transition (this one's when terminal): centre of the NBP's next crop."""
    reward: float
    """Task reward: `TERMINAL_REWARD` at the last waypoint, else 0."""
    terminal: bool
    """The last waypoint: no bootstrap."""
    cut: bool = False
    """Its chain goes on to waypoint j + 1 but is not stored beyond it (`AugmentConfig.tails` off): it bootstraps."""
    demonstrated: bool = True
    """A viewpoint decision the demonstrator made: the start is pre_j, where it decided (a sweep or motion frame is a
    state it passed through), and the label is k_v[j]'s camera (not a sweep frame on the way to it). The rows a
    viewpoint-choosing NBV's supervised terms imitate (`demo_weights`)."""
    shift: np.ndarray = field(default_factory=lambda: np.zeros(3, dtype=np.float32))
    """Translation (3,) m of the whole transition, scene and labels alike, in `demo_rows` (`AugmentConfig.shift`); the
    labels here stay in the recorded scene's frame."""


def keyframe_pairs(stages: np.ndarray, keyframes: np.ndarray, waypoints: np.ndarray) -> list[KeyframePair]:
    """Per-waypoint frame indices of a demo from its per-frame stage, keyframe flag and waypoint index."""
    stages, keyframes, waypoints = (np.asarray(a) for a in (stages, keyframes, waypoints))
    pairs, pre = [], 0
    for j in range(int(waypoints.max(initial=-1)) + 1):
        mine = np.flatnonzero(waypoints == j)
        view = [int(f) for f in mine if stages[f] == VIEWPOINT_STAGE and keyframes[f]]
        pose = [int(f) for f in mine if stages[f] == WAYPOINT_STAGE and keyframes[f]]
        if len(view) != 1 or len(pose) != 1 or not pre < view[0] < pose[0]:
            raise ValueError(f"waypoint {j}: expected one viewpoint keyframe then one waypoint keyframe after "
                             f"frame {pre}, got {view} and {pose}")
        sweep = tuple(int(f) for f in mine if stages[f] == VIEWPOINT_STAGE and not keyframes[f])
        motion = tuple(int(f) for f in mine if stages[f] == MOTION_STAGE)
        if any(not view[0] < f < pose[0] for f in motion):
            raise ValueError(f"waypoint {j}: motion frames {motion} lie outside ({view[0]}, {pose[0]})")
        pairs.append(KeyframePair(j, pre, sweep, view[0], pose[0], motion))
        pre = pose[0]
    return pairs


def plan_frames(pairs: list[KeyframePair], config: AugmentConfig) -> list[list[tuple[int, int, int]]]:
    """The chains of (waypoint, start frame, post-NBV frame) transitions, in order (see the module docstring)."""
    raw = [(p.waypoint, p.pre, p.view) for p in pairs]
    if not config.enabled:
        return [raw] if raw else []
    chains = []
    for j, p in enumerate(pairs):
        if not config.sweeps:
            chains.append(raw[j:])
        else:
            candidates = (p.pre, *p.sweep, p.view)
            starts = [s for s in candidates if s == p.pre or s % config.every_n == 0]
            for s in starts:
                views = [v for v in p.sweep if v > s and v % config.every_n == 0]
                chains.extend([(p.waypoint, s, v), *raw[j + 1:]] for v in (*views, p.view))
        chains.extend([(p.waypoint, m, m), *raw[j + 1:]] for m in p.motion)
    if not config.tails:  # each distinct transition once: the raw chain whole, every other start on its own
        heads = [c[0] for c in chains if c[0] not in raw]
        chains = [raw, *([h] for h in dict.fromkeys(heads))]
    return chains


def jittered_roi(position: np.ndarray, config: AugmentConfig, rng: np.random.Generator) -> np.ndarray:
    """ROI label (3,): position + U(-r, r) per axis, r = roi_jitter * crop_half_extent (m)."""
    r = config.roi_jitter * config.crop_half_extent
    return (np.asarray(position, dtype=np.float64) + rng.uniform(-r, r, 3)).astype(np.float32)


def plan_transitions(stages: np.ndarray, keyframes: np.ndarray, waypoints: np.ndarray, cameras: np.ndarray,
                     pose_actions: np.ndarray, config: AugmentConfig,
                     rng: np.random.Generator) -> list[DemoTransition]:
    """Every transition of one demo, from per-frame stage / keyframe / waypoint / camera (F, 2) and poses (K, 8)."""
    pairs = keyframe_pairs(stages, keyframes, waypoints)
    pose_actions = np.asarray(pose_actions, dtype=np.float32)
    if len(pose_actions) != len(pairs):
        raise ValueError(f"{len(pairs)} waypoints in the frames but {len(pose_actions)} pose actions")
    last = len(pairs) - 1
    out = []
    for chain in plan_frames(pairs, config):
        # a cut chain's last row still needs its next crop: the next waypoint's ROI, drawn as its raw row's is
        rois = [jittered_roi(pose_actions[j, :3], config, rng) for j, _, _ in chain]
        if chain[-1][0] != last:
            rois.append(jittered_roi(pose_actions[chain[-1][0] + 1, :3], config, rng))
        shift = np.zeros(3, dtype=np.float32)
        if config.enabled and config.shift > 0:  # one move per chain: its rows bootstrap from each other
            shift = rng.uniform(-config.shift, config.shift, 3).astype(np.float32)
        for k, (j, start, view) in enumerate(chain):
            terminal = j == last
            out.append(DemoTransition(
                waypoint=j, start=start, view_frame=view, next_frame=pairs[j].pose,
                next_view_frame=pairs[j].pose if terminal else pairs[j + 1].view,
                view_label=np.asarray(cameras[view], dtype=np.float32), roi_label=rois[k],
                pose_label=pose_actions[j], next_roi=rois[k] if terminal else rois[k + 1],
                reward=TERMINAL_REWARD if terminal else 0.0, terminal=terminal,
                demonstrated=start == pairs[j].pre and bool(np.allclose(cameras[view], cameras[pairs[j].view])),
                cut=not terminal and k == len(chain) - 1, shift=shift))
    return out


def plan_episode(episode, config: AugmentConfig, rng: np.random.Generator) -> list[DemoTransition]:
    """`plan_transitions` for a `DemoEpisode` (successful, with frames)."""
    if not episode.success or not episode.frames:
        raise ValueError(f"demo seed {episode.seed} of {episode.task} failed ({episode.failure}); it has no frames")
    f = episode.frames
    return plan_transitions(np.array([x.stage for x in f]), np.array([x.keyframe for x in f]),
                            np.array([x.waypoint for x in f]), np.stack([x.camera for x in f]),
                            np.stack(episode.pose_actions), config, rng)


# -- plans -> replay rows -------------------------------------------------------------------------
def demo_weights(plan: Sequence[DemoTransition], views: bool, balance: bool) -> torch.Tensor:
    """A layer's weights (T,) of a demo's planned rows in its supervised terms (margin, cross-entropy; BC), mean 1.

    `views` (an NBV choosing viewpoints): only the demonstrator's viewpoint decisions count, pre_j to k_v[j]
    (`DemoTransition.demonstrated`); the other rows are TD rows for it. A sweep frame on the way to the view is no
    view to imitate: the sweep's frames from one start are equally labelled, and imitating them all learns the
    plateau's mode. Sweep and motion starts are states the demonstrator passed through, and their many "go on" and
    "stay" labels outvoted the first view's move.
    `balance`: each waypoint weighs the same in sum (the chains store a later waypoint once per earlier start, so
    the first weighs least).
    """
    kept = torch.tensor([t.demonstrated or not views for t in plan], dtype=torch.float32)
    if balance:
        waypoint = torch.tensor([t.waypoint for t in plan])
        count = torch.zeros(int(waypoint.max()) + 1).index_add_(0, waypoint, kept)
        kept = kept / count[waypoint].clamp(min=1.0)
    return kept * (len(plan) / kept.sum())


def scene_frame(frames: Sequence[Frame], index: int, sweeps: bool) -> int:
    """The frame whose scene `index` shows to the method's cameras: itself, or for fixed cameras the last
    frame before its camera sweep (sweep frames and viewpoint keyframes only moved the active camera)."""
    if sweeps:
        return index
    while index > 0 and frames[index].stage == VIEWPOINT_STAGE:
        index -= 1
    return index


def frame_extra(frames: Sequence[Frame], camera: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
    """The `extra` observation entries (F, ...) of stored frames; `camera` (2,) overrides their viewpoint."""
    extra = {"tcp_pose": torch.from_numpy(np.stack([f.tcp_pose for f in frames])).float(),
             "gripper_open": torch.tensor([f.gripper_open for f in frames], dtype=torch.float32),
             "finger_qpos": torch.from_numpy(np.stack([f.finger_qpos for f in frames])).float(),
             "camera": torch.from_numpy(np.stack([f.camera for f in frames])).float(),
             "phase": torch.ones(len(frames))}
    if camera is not None:
        extra["camera"] = camera.float().reshape(1, 2).expand(len(frames), 2).clone()
    return extra


def stored_obs(frames: Sequence[Frame]) -> dict:
    """A raw observation (batch = frames) of the active camera, from what the recorder stored."""
    return {"sensor_data": {"active": {"rgb": torch.from_numpy(np.stack([f.rgb for f in frames])),
                                       "depth": torch.from_numpy(np.stack([f.depth for f in frames]))}},
            "sensor_param": {"active": {"intrinsic_cv": torch.from_numpy(np.stack([f.intrinsic for f in frames])),
                                        "extrinsic_cv": torch.from_numpy(np.stack([f.extrinsic for f in frames]))}},
            "extra": frame_extra(frames)}


def obs_logodds(obs: Mapping, cameras: Sequence[str], bounds: torch.Tensor, config: OccupancyConfig) -> torch.Tensor:
    """Log-odds grid (N, R, R, R) of the named cameras of a raw observation (summed over cameras)."""
    views = [(obs["sensor_data"][c]["depth"], obs["sensor_param"][c]["intrinsic_cv"],
              obs["sensor_param"][c]["extrinsic_cv"]) for c in cameras]
    return rewards.views_logodds(views, bounds, config)


def _take(inp: Mapping[str, torch.Tensor], index: torch.Tensor) -> dict[str, torch.Tensor]:
    """Rows `index` of every preprocessed input."""
    return {k: v[index.to(v.device)] for k, v in inp.items()}


@torch.no_grad()
def demo_rows(stack, episode: DemoEpisode, plan: Sequence[DemoTransition],
              views: DemoViews | None = None) -> tuple[dict[str, torch.Tensor], torch.Tensor, torch.Tensor]:
    """Replay rows (T, ...) of a `Stack` for a demo's planned transitions, with terminal and timeout (T,).

    Active-camera stacks read the stored images; fixed-camera stacks need `views` (`demos.views.DemoViews` on an
    env of their camera set) for their cameras' pictures of the stored states.
    """
    cfg = stack.config
    frames = episode.frames
    sweeps = stack.active
    needed = sorted({scene_frame(frames, i, sweeps) for t in plan
                     for i in (t.start, t.view_frame, t.next_frame, t.next_view_frame)})
    if sweeps:
        obs = stored_obs([frames[i] for i in needed])
    else:
        if views is None:
            raise ValueError(f"{cfg.name} sees fixed cameras: demo_rows needs views of the demo states (DemoViews)")
        obs = {**views.observe(episode, needed, stack.cameras),
               "extra": frame_extra([frames[i] for i in needed], views.initial_view)}
    pos = {f: k for k, f in enumerate(needed)}

    def col(attr: str) -> torch.Tensor:
        return torch.tensor([pos[scene_frame(frames, getattr(t, attr), sweeps)] for t in plan])

    def label(attr: str) -> torch.Tensor:
        return torch.from_numpy(np.stack([getattr(t, attr) for t in plan])).float()

    start, view, nxt, next_view = col("start"), col("view_frame"), col("next_frame"), col("next_view_frame")
    inp = stack.inputs(obs)
    shift = label("shift")

    def moved(frame: torch.Tensor) -> dict[str, torch.Tensor]:
        """The rows' inputs of their frames `frame` (T,), points and tool moved by each row's shift."""
        rows = _take(inp, frame)
        rows["points"] = rows["points"] + shift[:, None].to(rows["points"])
        rows["proprio"] = rows["proprio"].clone()
        rows["proprio"][:, PROPRIO_POSITION] += shift.to(rows["proprio"])
        return rows

    scene_voxels, scene_proprio = stack.nbv.inputs(moved(start))
    next_scene_voxels, next_scene_proprio = stack.nbv.inputs(moved(nxt))
    views = inp["view"]
    pose_label = label("pose_label")
    pose_label[:, :3] += shift
    index, bins, centre = stack.encode_roi(label("roi_label") + shift, label("view_label"), views[start])
    if not cfg.roi_label_jitter:  # the depth-0 label is the waypoint's own voxel; the jitter moves the crop only
        index, bins, _ = stack.encode_roi(pose_label[:, :3], label("view_label"), views[start])
    nbp_voxels, nbp_proprio = stack.nbp_inputs(moved(view), centre)
    nbp_index, nbp_bins = stack.nbp.encode(pose_label, centre, views[view])
    _, _, next_centre = stack.encode_roi(label("next_roi") + shift, views[next_view], views[nxt])
    next_voxels, next_proprio = stack.nbp_inputs(moved(next_view), next_centre)

    t = len(plan)
    nbv_aux, nbp_aux = torch.zeros(t), torch.zeros(t)
    if cfg.aux_rewards:
        occ = OccupancyConfig(stride=cfg.occupancy_stride, samples=cfg.occupancy_samples)
        bounds = stack.nbv.bounds(1)[0].cpu()
        stats = rewards.ROIStatistics(obs_logodds(obs, stack.cameras, bounds, occ), bounds, cfg.occupied_probability)
        target = label("pose_label")[:, :3]
        nbp_aux = rewards.demo_interaction_reward(stats.nonempty(view, target, cfg.roi_size), cfg.reach_reward)
        nbv_aux = nbp_aux.clone()
        if cfg.choose_view:
            before, after = stats.entropy_of(start, target, cfg.roi_size), stats.entropy_of(view, target, cfg.roi_size)
            nbv_aux += rewards.entropy_reward(before, after, cfg.entropy_k)
    rows = {**stack.nbv.layer_config.keys.row(
                voxels=scene_voxels.half(), proprio=scene_proprio, voxel_index=index, head_bins=bins,
                aux_reward=nbv_aux, next_voxels=next_scene_voxels.half(), next_proprio=next_scene_proprio),
            **stack.nbp.layer_config.keys.row(
                voxels=nbp_voxels.half(), proprio=nbp_proprio, voxel_index=nbp_index, head_bins=nbp_bins,
                aux_reward=nbp_aux, next_voxels=next_voxels.half(), next_proprio=next_proprio),
            stack.nbv.layer_config.keys.demo_weight: demo_weights(plan, cfg.choose_view, cfg.demo_balance),
            stack.nbp.layer_config.keys.demo_weight: demo_weights(plan, False, cfg.demo_balance),
            TASK_REWARD.name: torch.tensor([x.reward for x in plan], dtype=torch.float32)}
    terminal = torch.tensor([x.terminal for x in plan])
    return {k: v.cpu() for k, v in rows.items()}, terminal, torch.tensor([x.cut for x in plan], dtype=torch.bool)
