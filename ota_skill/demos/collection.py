"""Demo collection: record the seeds of a task that the cache lacks (or all, forced), reuse the rest.

Every seed is recorded on an env of its own (about 0.3 s to make after the first): PhysX keeps contact state
across resets, so a demo recorded after other episodes on the same env differs from the contact phase on
(press_switch seed 6 alone and after seed 5: task state up to 0.5 apart). With one env per seed a cached demo
depends on the task, the seed and the code only, not on which seeds the cache lacked when it was filled.
"""

from __future__ import annotations

import time

from ota_skill import tasks
from ota_skill.versions import task_version

from .record import record_demo
from .storage import DEFAULT_ROOT, DemoStore


def collect(task: str, episodes: int, first_seed: int = 0, root=DEFAULT_ROOT, force: bool = False,
            quiet: bool = False) -> tuple[int, dict[int, str]]:
    """Record seeds first_seed.. first_seed+episodes-1 of a task; returns (successes, failures by seed)."""
    env_cls = tasks.env_class(task)
    store = DemoStore(task, task_version(env_cls), root)
    ok, failures = 0, {}
    for seed in range(first_seed, first_seed + episodes):
        t0 = time.time()
        if store.has(seed) and not force:
            ep, how = store.read(seed), "cached"
        else:
            env = tasks.make(task, render_backend="cpu")
            ep, how = record_demo(env, task, seed), "recorded"
            env.close()
            store.write(ep)
        ok += ep.success
        if not ep.success:
            failures[seed] = ep.failure
        if not quiet:
            print(f"{task} seed {seed}: {'success' if ep.success else 'FAIL ' + ep.failure} "
                  f"({how}, {len(ep.frames)} frames, {time.time() - t0:.1f} s)", flush=True)
    return ok, failures
