"""Seeded resets of a ManiSkill env through its wrappers, one seed per parallel env."""

import torch


def reset_envs(env, seeds: list[int], env_idx: list[int] | None = None):
    """`env.reset` (through its wrappers) with one seed per env: an int at num_envs 1 (which also seeds gymnasium's
    ``np_random``), the list otherwise; with `env_idx` (not all envs) only those, by ManiSkill's partial reset,
    `seeds` still holding one seed per env. Returns what `env.reset` returns."""
    base = env.unwrapped
    if base.num_envs == 1:
        return env.reset(seed=int(seeds[0]))
    if env_idx is None or len(env_idx) == base.num_envs:
        return env.reset(seed=list(seeds))
    return env.reset(seed=list(seeds), options={"env_idx": torch.tensor(list(env_idx), device=base.device)})
