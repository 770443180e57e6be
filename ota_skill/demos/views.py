"""What the fixed cameras saw of the demos: their pictures of the stored states, rendered once and cached.

A demo stores the active camera's pictures only (`demos.record`); a fixed-camera method (C2F-ARM's cameras,
the Oracle) trains on the same states as its own cameras see them (`agents.augment.demo_rows`). A camera's
picture of a state depends on the task, the seed (the scene's randomisation) and the state, not on the other
cameras of the env nor on the order the states are set, so each camera's pictures are rendered once per demo
frame and kept beside the demos, in ``<demo dir>/views/<camera>/seed_<k>.h5`` (datasets ``frame`` (F,) the
frame indices held, ascending, and ``rgb``, ``depth``, ``intrinsic_cv``, ``extrinsic_cv`` as the env's
sensor data and parameters); the demo dir is the task's code version, so a change of task or sim code re-keys
them with the demos. A file grows as runs ask for frames it lacks and is replaced atomically.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import h5py
import numpy as np
import torch

from ota_skill.utils.files import atomic_path

from .record import DemoEpisode

PICTURE = ("rgb", "depth")
"""A camera's sensor data kept per frame."""
PARAMS = ("intrinsic_cv", "extrinsic_cv")
"""A camera's sensor parameters kept per frame."""


class DemoViews:
    """Fixed-camera observations of stored demo frames: read from the cache, the missing ones rendered on `env`
    (num_envs = 1, its camera set holding the cameras asked for) and cached; `cache_dir` None renders every time."""

    def __init__(self, env, cache_dir: Path | str | None):
        self.env, self.dir = env, None if cache_dir is None else Path(cache_dir) / "views"

    @property
    def initial_view(self) -> torch.Tensor:
        """The viewpoint a fixed-camera env reports (2,): its grid's initial view."""
        return self.env.unwrapped.grid.initial(1)[0]

    def path(self, camera: str, seed: int) -> Path:
        """The cache file of one camera and demo seed."""
        return self.dir / camera / f"seed_{seed}.h5"

    def observe(self, episode: DemoEpisode, frames: Sequence[int], cameras: Sequence[str]) -> dict:
        """`sensor_data` and `sensor_param` of `cameras` (batch = `frames`, indices into the episode's frames)."""
        held = {c: self._read(c, episode.seed) for c in cameras}
        missing = sorted({f for c in cameras for f in frames if f not in held[c]})
        if missing:
            rendered = self._render(episode, missing, cameras)
            for c in cameras:
                new = {f: rendered[f][c] for f in missing if f not in held[c]}
                held[c].update(new)
                if self.dir is not None and new:
                    self._write(c, episode.seed, held[c])
        return {"sensor_data": {c: {k: torch.from_numpy(np.stack([held[c][f][k] for f in frames])) for k in PICTURE}
                                for c in cameras},
                "sensor_param": {c: {k: torch.from_numpy(np.stack([held[c][f][k] for f in frames])) for k in PARAMS}
                                 for c in cameras}}

    def _render(self, episode: DemoEpisode, frames: Sequence[int], cameras: Sequence[str]) -> dict:
        """Frame -> camera -> pictures and parameters, rendered at the stored states after a reset to the seed."""
        base = self.env.unwrapped
        self.env.reset(seed=episode.seed)
        out = {}
        for f in frames:
            base.set_state(torch.as_tensor(episode.frames[f].state)[None].to(base.device))
            obs = base.get_obs()
            out[f] = {c: {k: obs[group][c][k][0].cpu().numpy() for group, keys in
                          (("sensor_data", PICTURE), ("sensor_param", PARAMS)) for k in keys} for c in cameras}
        return out

    def _read(self, camera: str, seed: int) -> dict[int, dict[str, np.ndarray]]:
        """Frame -> pictures and parameters held for one camera and seed (empty without a file)."""
        if self.dir is None or not self.path(camera, seed).exists():
            return {}
        with h5py.File(self.path(camera, seed), "r") as h:
            data = {k: h[k][()] for k in (*PICTURE, *PARAMS)}
            return {int(f): {k: v[i] for k, v in data.items()} for i, f in enumerate(h["frame"][()])}

    def _write(self, camera: str, seed: int, held: dict[int, dict[str, np.ndarray]]) -> None:
        """Replace one camera's cache file with every frame held."""
        frames = sorted(held)
        with atomic_path(self.path(camera, seed)) as tmp, h5py.File(tmp, "w") as h:
            h.create_dataset("frame", data=np.array(frames, dtype=np.int64))
            for k in (*PICTURE, *PARAMS):
                data = np.stack([held[f][k] for f in frames])
                h.create_dataset(k, data=data, compression="gzip" if data.ndim >= 3 else None)
