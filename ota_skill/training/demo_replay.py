"""Demos -> replay: a task's recorded demos, sampled as the method says (`augment.plan_episode`), as replay rows."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ota_skill import tasks
from ota_skill.agents import augment
from ota_skill.agents.methods import MethodConfig
from ota_skill.agents.replay import PrioritizedReplayBuffer
from ota_skill.agents.stack import Stack
from ota_skill.demos.collection import collect
from ota_skill.demos.storage import DEFAULT_ROOT, DemoStore
from ota_skill.demos.views import DemoViews
from ota_skill.versions import task_version


def augment_config(cfg: MethodConfig) -> augment.AugmentConfig:
    """The demo sampling of a method."""
    return augment.AugmentConfig(enabled=cfg.augmentation, every_n=cfg.augment_every_n, roi_jitter=cfg.roi_jitter,
                                 sweeps=cfg.active, tails=cfg.augment_tails, shift=cfg.demo_shift)


def demo_store(task: str, root=DEFAULT_ROOT) -> DemoStore:
    """The demo cache of a task at its current code version."""
    return DemoStore(task, task_version(tasks.env_class(task)), root)


def demo_episodes(task: str, count: int, root=DEFAULT_ROOT, first_seed: int = 0) -> list:
    """The successful demos among seeds first_seed .. first_seed + count - 1 (recorded when missing)."""
    if count == 0:
        return []
    collect(task, count, first_seed=first_seed, root=root, quiet=True)
    store = demo_store(task, root)
    return [ep for s in range(first_seed, first_seed + count) if (ep := store.read(s)).success]


def demo_views(env, task: str, root=DEFAULT_ROOT) -> DemoViews:
    """What the fixed cameras of `env` see of a task's demos, cached beside them (`demos.views`)."""
    return DemoViews(env, demo_store(task, root).dir)


def fill_demos(stack: Stack, replay: PrioritizedReplayBuffer, episodes: list, rng: np.random.Generator,
               views: DemoViews | None = None, augmented: bool = True) -> int:
    """Add every demo's planned transitions (with the method's n-step returns) to the replay; returns how many.
    A fixed-camera stack needs `views`, its cameras' pictures of the demo states; `augmented` False adds the raw
    keyframe transitions only (the demonstrator's own decisions)."""
    added = 0
    config = replace(augment_config(stack.config), enabled=augmented and stack.config.augmentation)
    for ep in episodes:
        plan = augment.plan_episode(ep, config, rng)
        replay.add(*stack.n_step_rows(*augment.demo_rows(stack, ep, plan, views)))
        added += len(plan)
    return added
