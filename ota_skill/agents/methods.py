"""The compared methods as configs: one JSON per method in `baselines/`, read into `MethodConfig`.

Every method is the same two-layer Q-attention stack (`ota_skill.agents.stack`) with different
switches (paper Sec. V-B; docs/method.md section 9):

* `ours`: NBV (ROI + viewpoint) -> NBP on the active camera, alignment, augmentation, aux rewards.
* `c2f_<cams>`: C2F-ARM, two coarse-to-fine depths (1 m scene -> 0.3 m crop) on fused fixed cameras,
  no viewpoint choice, no aux rewards, C2FARM's 0.75 crop jitter.
* `bc_active`: the NBV/NBP networks trained by cross-entropy on the demo actions only (no RL, no
  online episodes).
* `random_active`: `ours` with the NBV learning rate 0 (viewpoint and ROI stay at random init).
* `oracle`: all fixed cameras fused, NBV's ROI inference kept, no viewpoint choice.

A JSON file may name another method under `"extends"` and list only what differs, so each number
is written once (in `ours.json`). Ablations (`names.ABLATIONS`) and demo-count variants
(`names.DEMO_VARIANTS`) without a file of their own are derived from `ours`. Field values are at the
paper's scale; a training profile (`ota_skill.training.profiles`) overrides the scale fields.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, fields, replace
from importlib import resources
from pathlib import Path

from ota_skill.agents.schedule import LR_SCHEDULES
from ota_skill.names import ABLATION_COMPONENTS, ABLATIONS, DEMO_VARIANTS
from ota_skill.sim.cameras import parse_camera_set
from ota_skill.sim.viewpoints import GRIDS

BASELINES_DIR = resources.files("ota_skill") / "baselines"
"""Where the method JSONs live: package data in `ota_skill/baselines/` (the repository's `baselines/` links there)."""
QUATERNION_SIGNS = ("w", "largest")
"""Sign rules of the proprio's tool quaternion (`discretise.signed_quaternion`)."""
MAX_DEMO_SHIFT = 0.125
"""Largest `MethodConfig.demo_shift` (m): PerAct's and RVT's +-0.125 m; more moves a task out of the 1 m scene grid."""
LOSSES = ("td", "bc")
"""Training losses: `td` = double-DQN from prioritised replay; `bc` = supervised cross-entropy on demos."""


ADDED_FIELD_DEFAULTS = {"nbv_margin_lambda": 0.0, "nbp_margin_lambda": 0.0, "margin": 0.8, "ce_lambda": 0.0,
                        "lr_schedule": "constant", "lr_warmup": 0, "roi_label_jitter": True,
                        "proprio_quaternion": "w", "demo_balance": False, "voxel_head": False,
                        "augment_tails": True, "demo_keyframes": 0, "demo_shift": 0.0}
"""Fields added after run configs were first stored (run directories, exported submissions), with the values
that train as those runs did: a stored config without them reads as these."""


@dataclass(frozen=True)
class MethodConfig:
    """One method, fully resolved. Units in brackets; 'released' = the authors' config (docs/method.md)."""

    name: str
    """Method name (`ota_skill.names`)."""
    description: str
    """What the method is and where it departs from the paper or the released code."""
    camera_set: str
    """Cameras the method sees (`ota_skill.sim.cameras.CAMERA_SETS`); `active` has an observe phase."""
    choose_view: bool
    """The depth-0 layer also chooses the next viewpoint (NBV heads); needs the active camera."""
    align: bool
    """Viewpoint-centric voxel alignment (paper Sec. IV-B); only meaningful with the active camera."""
    augmentation: bool
    """Viewpoint-aware demo augmentation T_a (paper Sec. IV-C); False keeps the raw keyframe transitions."""
    augment_every_n: int
    """Stride of re-sampled start / post-NBV frames [frames]; 1 = every 10 deg sweep step (released: every 10 of
    1 deg)."""
    demo_keyframes: int
    """Raw keyframe transitions of the demos (the demonstrator's own decisions, no augmentation), drawn uniformly, added
    to every update's prioritised batch [rows] (released 0: the batch is the prioritised sample only)."""
    augment_tails: bool
    """Whether every demo start's chain goes on through the later waypoints (released: a later waypoint is stored once
    per earlier start) or each distinct transition is stored once (`augment.AugmentConfig.tails`)."""
    demo_shift: float
    """Largest translation per axis of an augmented demo chain's scene and labels (`augment.AugmentConfig.shift`; PerAct
    and RVT +-0.125) [m] (released 0: the recorded scenes only)."""
    roi_jitter: float
    """ROI label jitter as a fraction of the 0.15 m crop half extent [-] (released 0.65; C2FARM 0.75)."""
    roi_label_jitter: bool
    """Whether the depth-0 layer's ROI label carries that jitter (released: the label and the NBP's crop centre are
    the jittered point) or is the waypoint's own position, the jitter moving the NBP's crop only."""
    aux_rewards: bool
    """Task-agnostic auxiliary rewards (paper Sec. IV-D): r_i both layers, r_e NBV only (with choose_view)."""
    demos: int
    """Demonstrations in the replay [episodes] (paper 30; demo ablation 0, 15)."""
    loss: str
    """`td` (few-shot RL, double DQN) or `bc` (cross-entropy on demo actions only)."""
    online: bool
    """Collect online episodes while training (False for BC: demos only)."""
    explore_std: float
    """Std of the rounded Gaussian noise on chosen voxel indices in training rollouts [voxels]; 0 = greedy
    (released)."""
    viewpoint_grid: str
    """Viewpoint grid (`ota_skill.sim.viewpoints.GRIDS`): `paper` or `released`."""
    nbv_lr: float
    """Adam learning rate of the depth-0 (NBV / ROI) layer [-] (paper 5e-4; Random baseline 0)."""
    nbp_lr: float
    """Adam learning rate of the NBP layer [-] (paper 5e-4)."""
    weight_decay: float
    """Adam weight decay [-] (released 1e-6)."""
    grad_clip: float
    """Gradient clip by value [-] (released 0.01)."""
    tau: float
    """Soft target update rate per update [-] (released 0.0025)."""
    gamma: float
    """Discount per transition [-] (released 0.99)."""
    n_step: int
    """TD horizon: rewards summed before the bootstrap (`ota_skill.agents.returns`) [transitions] (released 1)."""
    l1_lambda: float
    """Weight of the L1 penalty on Q values [-] (released 1.0)."""
    reward_scale: float
    """Factor on the stored task reward (success stored as 100) [-] (released 0.01)."""
    nbv_margin_lambda: float
    """Weight of DQfD's large-margin loss on the depth-0 layer's demo rows [-] (released 0: TD and L1 only)."""
    nbp_margin_lambda: float
    """Weight of DQfD's large-margin loss on the NBP layer's demo rows [-] (released 0: TD and L1 only)."""
    margin: float
    """Margin of the large-margin loss [Q units] (DQfD 0.8)."""
    ce_lambda: float
    """Weight of the cross-entropy on demo rows beside TD, both layers (`losses.cross_entropy`; C2FARM-BC, PerAct)
    [-] (released 0: TD and L1 only)."""
    demo_balance: bool
    """Whether each waypoint of a demo weighs the same in the supervised terms (margin, cross-entropy; BC), or each
    stored row does (released chains hold a later waypoint once per earlier start) (`augment.demo_weights`)."""
    lr_schedule: str
    """Learning-rate schedule over the run's updates (`agents.schedule`: released `constant`; `cosine`)."""
    lr_warmup: int
    """Updates of linear warm-up of the `cosine` schedule [updates] (released 0)."""
    proprio_quaternion: str
    """Sign rule of the tool quaternion in both layers' proprio input (`discretise.signed_quaternion`: ``w``, w >= 0,
    as this project has fed it; ``largest``, steady for a tool pointing down)."""
    voxel_head: bool
    """Whether both layers' heads (rotation and gripper; viewpoint) also read the U-Net's features at the chosen voxel
    (RVT-2, PerAct) or, as released, only the pooled features of the whole grid (`network.QAttentionNet`)."""
    width: int
    """U-Net conv kernels [channels] (paper 64)."""
    latent: int
    """1x1 bottleneck of the inception blocks' 3x3 branches [channels] (released 32)."""
    dense_feats: int
    """Hidden units of the dense head [units] (released 128)."""
    updates: int
    """Gradient updates of the whole run [updates] (paper 40,000)."""
    batch_size: int
    """Transitions per update [transitions] (paper 128)."""
    replay_capacity: int
    """Replay buffer capacity [transitions] (released 1e5)."""
    replay_alpha: float
    """PER priority exponent [-] (released 0.7)."""
    replay_beta: float
    """PER importance-weight exponent [-] (released 1.0)."""
    replay_ratio: float
    """Max (batch_size * updates) / (online transitions added) [-] (released 128); updates wait for data above it."""
    warmup: int
    """Transitions in the replay (demos included) before the first update [transitions] (released 200)."""
    reach_reward: float
    """Magnitude of r_i [-] (released 0.02)."""
    reach_radius: float
    """Achieved gripper to ROI centre distance for "reachable" [m] (released 0.22)."""
    entropy_k: float
    """k of r_e = k * dE [-] (paper 1.0)."""
    roi_size: float
    """Side of the ROI cube of r_e and r_i [m] (released 0.25)."""
    occupied_probability: float
    """Voxel occupancy probability above which the ROI counts as non-empty [-] (released 0.7)."""
    occupancy_stride: int
    """Cast an entropy ray at every n-th pixel per axis [pixels] (released 1)."""
    occupancy_samples: int
    """Samples per entropy ray [samples] (released 128)."""

    def __post_init__(self):
        cams = parse_camera_set(self.camera_set)
        if self.choose_view and "active" not in cams:
            raise ValueError(f"{self.name}: choose_view needs the active camera, camera_set is {self.camera_set!r}")
        if "active" in cams and not self.choose_view:
            raise ValueError(f"{self.name}: the active camera needs choose_view (nothing else moves it)")
        if self.loss not in LOSSES:
            raise ValueError(f"{self.name}: loss must be one of {LOSSES}, got {self.loss!r}")
        if self.lr_schedule not in LR_SCHEDULES or not 0 <= self.lr_warmup <= max(self.updates, 0):
            raise ValueError(f"{self.name}: lr_schedule must be one of {LR_SCHEDULES} and 0 <= lr_warmup <= updates, "
                             f"got {self.lr_schedule!r}, {self.lr_warmup}")
        if self.proprio_quaternion not in QUATERNION_SIGNS:
            raise ValueError(f"{self.name}: proprio_quaternion must be one of {QUATERNION_SIGNS}")
        if self.viewpoint_grid not in GRIDS:
            raise ValueError(f"{self.name}: unknown viewpoint grid {self.viewpoint_grid!r} ({sorted(GRIDS)})")
        if self.n_step < 1:
            raise ValueError(f"{self.name}: n_step must be >= 1, got {self.n_step}")
        if self.demo_keyframes < 0 or (self.demo_keyframes and not self.demos):
            raise ValueError(f"{self.name}: demo_keyframes must be >= 0, and needs demos")
        if not 0.0 <= self.demo_shift <= MAX_DEMO_SHIFT:
            raise ValueError(f"{self.name}: demo_shift must lie in [0, {MAX_DEMO_SHIFT}] m, got {self.demo_shift}")
        if self.demos < 0 or self.updates < 0 or self.batch_size < 1 or self.replay_capacity < 1:
            raise ValueError(f"{self.name}: demos/updates must be >= 0, batch_size/replay_capacity >= 1")
        if not self.online and self.demos == 0:
            raise ValueError(f"{self.name}: without online episodes a method needs demos")
        if self.loss == "bc" and self.online:
            raise ValueError(f"{self.name}: BC learns from demos only; set online to false")

    @property
    def cameras(self) -> tuple[str, ...]:
        """Camera names of `camera_set`."""
        return parse_camera_set(self.camera_set)

    @property
    def active(self) -> bool:
        """Whether the method moves the active camera (an observe phase before every act)."""
        return "active" in self.cameras

    def to_dict(self) -> dict:
        """Plain dict of every field (what the run directory stores)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict) -> MethodConfig:
        """Build from a dict holding every field (a field of `ADDED_FIELD_DEFAULTS` may be absent: a config stored
        before it existed); unknown or missing keys are an error."""
        values = {**ADDED_FIELD_DEFAULTS, **values}
        names = {f.name for f in fields(cls)}
        unknown, missing = sorted(set(values) - names), sorted(names - set(values))
        if unknown or missing:
            raise ValueError(f"method config: unknown fields {unknown}, missing fields {missing}")
        return cls(**values)


def _read(name: str, root: Path, seen: tuple[str, ...] = ()) -> dict:
    """The field dict of `<root>/<name>.json` with its `extends` chain resolved."""
    path = root / f"{name}.json"
    if name in seen:
        raise ValueError(f"baselines: circular 'extends' {' -> '.join((*seen, name))}")
    raw = json.loads(path.read_text())
    base = raw.pop("extends", None)
    values = _read(base, root, (*seen, name)) if base else {}
    return {**values, **raw, "name": name}


def load_method(name: str, root: Path | str = BASELINES_DIR) -> MethodConfig:
    """The config of a method: its JSON file, else an ablation / demo variant derived from `ours`."""
    root = Path(root)
    if (root / f"{name}.json").exists():
        return MethodConfig.from_dict(_read(name, root))
    base = MethodConfig.from_dict(_read("ours", root))
    if name in ABLATIONS:
        flags = dict(zip(ABLATION_COMPONENTS, ABLATIONS[name]))
        off = ", ".join(c for c, on in flags.items() if not on)
        return replace(base, name=name, align=flags["align"], augmentation=flags["aug"], aux_rewards=flags["aux"],
                       description=f"Ours without {off} (derived from ours.json).")
    if name in DEMO_VARIANTS:
        return replace(base, name=name, demos=DEMO_VARIANTS[name],
                       description=f"Ours trained with {DEMO_VARIANTS[name]} demos (derived from ours.json).")
    known = sorted(p.stem for p in root.glob("*.json"))
    raise ValueError(f"unknown method {name!r}: use one of {known} or a name of ota_skill.names.ABLATIONS / "
                     "DEMO_VARIANTS")
