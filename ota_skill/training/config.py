"""What a training run is: its method config at a profile's scale (`resolve`) and what its run directory's
``config.json`` records (`run_config`)."""

from __future__ import annotations

from dataclasses import replace

from ota_skill import tasks
from ota_skill.agents.methods import MethodConfig, load_method
from ota_skill.training.profiles import Profile, get_profile
from ota_skill.versions import task_version, training_version

DEMO_ONLY = ("demo_keyframes",)
"""Profile overrides that act on a method's demos, so a method without demos (``ours_demos0``) keeps its own value."""


def resolve(method: str | MethodConfig, profile: str | Profile) -> MethodConfig:
    """The method config at a profile's scale (its `DEMO_ONLY` overrides only where the method has demos)."""
    p = get_profile(profile)
    cfg = load_method(method) if isinstance(method, str) else method
    overrides = {k: v for k, v in p.overrides.items() if cfg.demos or k not in DEMO_ONLY}
    cfg = replace(cfg, **{"nbv_lr": cfg.nbv_lr * p.lr_scale, "nbp_lr": cfg.nbp_lr * p.lr_scale, **overrides})
    return replace(cfg, demos=min(cfg.demos, p.max_demos)) if p.max_demos is not None else cfg


def run_config(task: str, method: str | MethodConfig, seed: int, profile: str | Profile) -> dict:
    """What a run directory's `config.json` records: everything that determines the training run.

    `demo_version` hashes the task and sim code behind the demos, `code_version` the agents, trainer and
    perception code with the resolved config (`ota_skill.versions`).
    """
    cfg = resolve(method, profile)
    return {"task": task, "method": cfg.name, "seed": seed, "profile": get_profile(profile).name,
            "demo_version": task_version(tasks.env_class(task)), "code_version": training_version(cfg.to_dict()),
            "config": cfg.to_dict()}
