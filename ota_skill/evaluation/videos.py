"""Episode videos: the scene from a fixed camera beside what the policy's cameras see, the arm's motion included.

`EpisodeVideo` is driven by `evaluator.run_episode`: a frame at reset, one after each observe phase
(the view the policy then acts on), one every `CONTROL_STEPS_PER_FRAME` control steps while the
executor drives the arm (through the env's ``on_control_step`` hook, as the demo recorder keeps its
motion frames) and one when the act phase has ended. A frame is the env's human-render camera
(``render_camera``, 512 x 512, a fixed view of the table) beside the policy's cameras rendered live
(`ota_skill.sim.cameras`, enlarged from 128 px), with a caption: task, env seed, step, phase, the demo
waypoint the episode goes for, and the execution status once the act has ended. Frames are composed with
ManiSkill's `tile_images` / `put_text_on_image` and written as H.264 mp4 (yuv420p) by
`imageio_ffmpeg.write_frames` (the ffmpeg binary imageio-ffmpeg ships), atomically (`ota_skill.utils.files`).

Rendering for the video changes no observation: the env renders its sensors afresh for every observation.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import imageio_ffmpeg
import numpy as np
from mani_skill.utils.visualization.misc import put_text_on_image, tile_images

from ota_skill.protocol import MAX_STEPS
from ota_skill.utils.files import atomic_path

CONTROL_STEPS_PER_FRAME = 5
"""Control steps between two motion frames (0.25 s of simulated time at the envs' 20 Hz control rate)."""
FPS = 10
"""Frames per second of the mp4: with a motion frame per 0.25 s of simulated time, the arm moves at 2.5x real time."""
SCENE_SIZE = 512
"""Height of a frame (px): the human-render camera's image size (`ActiveCameraEnv`)."""


def video_dir(root: str | Path, profile: str, task: str, method: str, seed: int) -> Path:
    """Where `--video` puts the episodes of one (profile, task, method or submission, seed index)."""
    return Path(root) / "videos" / profile / task / method / f"seed{seed}"


class EpisodeVideo:
    """Frames of one episode, written to `path` by `finish`."""

    def __init__(self, path: str | Path, task: str, every: int = CONTROL_STEPS_PER_FRAME, fps: int = FPS):
        if every < 1 or fps < 1:
            raise ValueError(f"every and fps must be >= 1, got {every}, {fps}")
        self.path, self.task, self.every, self.fps = Path(path), task, every, fps
        self.frames: list[tuple[np.ndarray, list[str]]] = []
        """(image, caption lines) per frame, captioned when written."""
        self._base, self._seed, self._caption, self._count, self._previous_hook = None, None, [], 0, None

    # -- driven by run_episode ---------------------------------------------------------------------
    def start(self, base, seed: int) -> None:
        """Attach to a reset env (num_envs = 1): hook its control steps and take the first frame."""
        self._base, self._seed = base, seed
        self._previous_hook = base.on_control_step
        base.on_control_step = self._on_control_step
        self._snap(["reset"])

    def frame(self, step: int, phase: str, note: str) -> None:
        """A frame at the end of a phase: `note` is the waypoint aimed at (observe) or the execution status (act)."""
        self._snap([f"step {step + 1}/{MAX_STEPS} {phase}", note if phase == "act" else f"next waypoint: {note}"])

    def moving(self, step: int, waypoint: str) -> None:
        """The caption of the motion frames of an act phase about to run."""
        self._caption = [f"step {step + 1}/{MAX_STEPS} act: moving", f"next waypoint: {waypoint}"]
        self._count = 0

    def finish(self, end: str) -> Path:
        """Detach from the env and write the mp4, the last frame also saying how the episode ended."""
        self._base.on_control_step, self._base = self._previous_hook, None
        self.frames[-1][1].append(f"episode: {end}")
        height, width = self.frames[0][0].shape[:2]
        with atomic_path(self.path) as tmp:  # the temp name does not end in .mp4: name the container
            writer = imageio_ffmpeg.write_frames(str(tmp), (width, height), fps=self.fps, codec="libx264",
                                                 macro_block_size=16, output_params=["-f", "mp4"])
            writer.send(None)
            try:
                for image, lines in self.frames:
                    writer.send(np.ascontiguousarray(put_text_on_image(image, lines)))
            finally:
                writer.close()
        return self.path

    # -- frames ------------------------------------------------------------------------------------
    def _on_control_step(self) -> None:
        """Every `every`-th control step of an act phase: a motion frame."""
        if self._previous_hook is not None:
            self._previous_hook()
        self._count += 1
        if self._count % self.every == 0:
            self._snap(list(self._caption))

    def _snap(self, lines: list[str]) -> None:
        """Render the scene and the policy's cameras now and keep the frame with its caption."""
        cameras = "+".join(self._base.camera_names)
        self.frames.append((self.render(), [f"{self.task}  env seed {self._seed}  | right: {cameras}", *lines]))

    def render(self) -> np.ndarray:
        """The fixed scene camera beside the policy's cameras (live), as one (H, W, 3) uint8 image."""
        base = self._base
        scene = np.asarray(base.render_rgb_array()[0].cpu().numpy(), dtype=np.uint8)
        base.scene.update_render(update_sensors=True, update_human_render_cameras=False)
        names = list(base.camera_names)
        size = SCENE_SIZE if len(names) == 1 else SCENE_SIZE // 2
        views = []
        for name in names:
            sensor = base.scene.sensors[name]
            sensor.capture()
            rgb = sensor.get_obs(rgb=True, depth=False, position=False, segmentation=False)["rgb"][0].cpu().numpy()
            views.append(cv2.resize(np.ascontiguousarray(rgb[..., :3]), (size, size), interpolation=cv2.INTER_NEAREST))
        return tile_images([scene, *views])
