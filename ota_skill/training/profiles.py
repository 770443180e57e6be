"""Training profiles: the scale a method trains at (`python -m ota_skill.train --profile`, `bench --profile`).

A profile overrides scale fields of a method config (`ota_skill.agents.methods.MethodConfig`) and may scale
its learning rates. `paper` keeps every released setting (40,000 updates, batch 128, width 64, lr 5e-4,
1-step TD; for a CUDA GPU); `quick` is the CPU profile of the leaderboard (about 3 minutes per task and
method and seed on one core); `standard` is quick's settings trained 4x longer with the CPU learning recipe
(`CPU_RECIPE`; 1000 updates, evaluated at 250, 500 and 1000: how a method grows with compute; at most about 15
CPU-minutes of training a run, and its fit and training-scene success scored); `smoke` is seconds
of learning, for tests. `describe` writes what a profile changes
against the released settings, for the leaderboard's budget lines. This module imports nothing heavy, so
the leaderboard can read it without the simulator.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from importlib import resources


@dataclass(frozen=True)
class Profile:
    """A training scale: overrides of `MethodConfig` fields plus run settings."""

    name: str
    """Profile name, recorded in every run."""
    overrides: dict = field(default_factory=dict)
    """MethodConfig field -> value at this scale (empty: the method's paper-scale values)."""
    lr_scale: float = 1.0
    """Multiplier on the method's learning rates (`nbv_lr`, `nbp_lr`; a rate of 0 stays 0) before `overrides`."""
    max_demos: int | None = None
    """Cap on the method's demo count (None: as the method says)."""
    checkpoint_every: int = 1000
    """Updates between checkpoints."""
    log_every: int = 100
    """Updates between metrics rows."""
    episodes: int = 100
    """Evaluation episodes per training seed of the protocol at this scale (paper: 100)."""
    seeds: int = 3
    """Training seeds per (method, task) of the protocol at this scale (paper: 3)."""
    num_envs: int = 1
    """Envs stepped together in the trainer's online episodes and the evaluation (more than one needs the GPU
    simulation; every profile here keeps 1: the N > 1 paths have not run on a GPU yet)."""
    eval_at: tuple[int, ...] = ()
    """Update counts before the last at which a benchmark run is also evaluated, one results row each (its
    checkpoint kept there as `agents.checkpoint.kept_checkpoint`): how a method grows with compute."""
    fit_heldout: int = 0
    """Held-out demos (the seeds after the training demos') a run's fit is also scored on: at its `eval_at` counts
    and its last update it scores its training demos and these (`training.fit.fit_scores`), one ``fit/...``
    metrics row each (0: no fit scores)."""
    train_scenes: int = 0
    """Closed-loop episodes on the scenes of training demos 0 .. N-1 at each evaluated checkpoint of a benchmark run
    (0: none)."""
    seconds_per_run: float = 6 * 3600
    """Wall time of one benchmark run on one worker (train + evaluate one task, method and seed; `bench`
    multiplies it by the runs it plans) (s): quick's the mean of its grid (192 runs, 365 min of sittings on 2 Ray
    workers; press_switch and open_drawer about 140 s, the six longer tasks 240-250 s); standard's from its grid on the
    recipe (40 runs on 2 Ray workers: 665-893 s of training a run alone, BC's last six runs 808 s each with their
    three evaluations); paper a guess of 6 GPU-hours, never measured."""

    def __post_init__(self):
        if self.train_scenes < 0:
            raise ValueError(f"train_scenes must be >= 0 (0: none), got {self.train_scenes}")


QUICK = dict(width=16, latent=8, batch_size=8, updates=250, replay_capacity=4096, replay_ratio=80, warmup=16,
             augment_every_n=3, occupancy_stride=4, occupancy_samples=32, n_step=10, l1_lambda=0.3)
"""quick's overrides: the net at width 16 / latent 8 / batch 8, which placed the NBP layer within one voxel of the
held-out keyframes more often than width 8 or batch 16 at every training budget measured, and had the best SR at
the grid's budget (docs/results.md, "The quick scale"), for 250 updates: the training CPU (about 2.4 min) that lets
the grid (8 methods x 8 tasks x 3 seeds) run in two sittings of 2.5 h on 2 cores."""

CPU_RECIPE = dict(ce_lambda=10.0, roi_label_jitter=False, lr_schedule="cosine", lr_warmup=50,
                  proprio_quaternion="largest", demo_keyframes=4, demo_shift=0.05)
"""The learning recipe measured at standard's settings (docs/results.md, "Fitting the demos"), one for every method
(BC keeps its cross-entropy loss, which makes `ce_lambda` moot there): cross-entropy beside TD, the depth-0 label
without the ROI jitter, warm-up and a cosine schedule, a quaternion sign steady for a tool pointing down, four of the
demonstrator's keyframe decisions beside every batch, and each augmented demo chain moved by up to 5 cm per axis
(chosen on open_drawer and press_switch; its confirmation tasks, which no choice used, are meat_off_grill and
basketball_in_hoop). In `standard` and `quick` alike; ``benchmarks/learning_curve.py --recipe`` trains with it."""

STANDARD = {**QUICK, "updates": 1000, **CPU_RECIPE}
"""standard's overrides: quick's net and batch for 1000 updates, with the CPU recipe (`CPU_RECIPE`)."""

PROFILES: dict[str, Profile] = {
    "smoke": Profile("smoke", dict(width=8, latent=4, dense_feats=32, batch_size=4, updates=6, replay_capacity=256,
                                   replay_ratio=12, warmup=4, augment_every_n=4, occupancy_stride=8,
                                   occupancy_samples=16),
                     max_demos=2, checkpoint_every=2, log_every=1, episodes=2, seeds=1, seconds_per_run=60),
    "quick": Profile("quick", {**QUICK, **CPU_RECIPE}, lr_scale=4.0, checkpoint_every=50, log_every=10, episodes=10,
                     seeds=3, fit_heldout=10, seconds_per_run=230),
    "standard": Profile("standard", STANDARD, lr_scale=4.0, checkpoint_every=250, log_every=20, episodes=10, seeds=1,
                        eval_at=(250, 500), fit_heldout=10, train_scenes=10, seconds_per_run=950),
    "paper": Profile("paper"),
}
"""Training profiles by name (the CLI's `--profile`), smallest first."""


def get_profile(profile: str | Profile) -> Profile:
    """A profile by name from `PROFILES`, or a `Profile` as it is (e.g. a benchmark's variant of one)."""
    if isinstance(profile, Profile):
        return profile
    if profile not in PROFILES:
        raise ValueError(f"unknown profile {profile!r}: use one of {sorted(PROFILES)}")
    return PROFILES[profile]


def describe(profile: str | Profile) -> str:
    """What a profile changes against the released settings (`ours.json`), e.g. ``updates 200 (released 40000)``."""
    p = get_profile(profile)
    released = json.loads(resources.files("ota_skill").joinpath("baselines", "ours.json").read_text())
    parts = [f"{k} {v} (released {released[k]})" for k, v in p.overrides.items() if released.get(k) != v]
    if p.lr_scale != 1.0:
        parts.insert(0, f"learning rates x{p.lr_scale:g}")
    if p.max_demos is not None:
        parts.append(f"at most {p.max_demos} demos")
    return ", ".join(parts) if parts else "the released settings"
