"""Demo collection: record the seeds of a task that the cache lacks (or all, forced), reuse the rest."""

from __future__ import annotations

import time

from ota_skill import tasks

from .record import record_episode
from .storage import DEFAULT_ROOT, DemoStore, task_version


def collect(task: str, episodes: int, first_seed: int = 0, root=DEFAULT_ROOT, force: bool = False,
            quiet: bool = False) -> tuple[int, dict[int, str]]:
    """Record seeds first_seed.. first_seed+episodes-1 of a task; returns (successes, failures by seed)."""
    env = None
    env_cls = tasks.env_class(task)
    store = DemoStore(task, task_version(env_cls), root)
    ok, failures = 0, {}
    for seed in range(first_seed, first_seed + episodes):
        t0 = time.time()
        if store.has(seed) and not force:
            ep, how = store.read(seed), "cached"
        else:
            if env is None:
                env = tasks.make(task, render_backend="cpu")
            ep, how = record_episode(env, task, seed), "recorded"
            store.write(ep)
        ok += ep.success
        if not ep.success:
            failures[seed] = ep.failure
        if not quiet:
            print(f"{task} seed {seed}: {'success' if ep.success else 'FAIL ' + ep.failure} "
                  f"({how}, {len(ep.frames)} frames, {time.time() - t0:.1f} s)", flush=True)
    if env is not None:
        env.close()
    return ok, failures
