"""Example submission: the task's scripted waypoints, each seen first from its demo viewpoint.

It shows the whole submission path (manifest, safetensors weights, the Policy interface).
Its one "weight" is a viewpoint offset in radians added to every demo viewpoint (zero here).
It is privileged: ``bind(env)`` hands it the simulator so it can read ``demo_keyframes()``.
"""

import torch


class ScriptedWaypoints:
    """Look from the demo viewpoint of the next scripted waypoint, then go to that waypoint."""

    def __init__(self, weights: dict, task: str):
        self.offset = weights["view_offset"].reshape(1, 2)
        self.task, self.env, self.plan = task, None, []

    def bind(self, env) -> None:
        """Receive the environment (privileged submissions only)."""
        self.env = env.unwrapped

    def reset(self) -> None:
        self.plan = list(self.env.demo_keyframes())

    def observe(self, obs) -> torch.Tensor:
        return self.env.grid.clip(self.plan[0].view + self.offset) if self.plan else obs["extra"]["camera"]

    def act(self, obs) -> torch.Tensor:
        if not self.plan:  # past the last waypoint: stay put
            return torch.cat([obs["extra"]["tcp_pose"], obs["extra"]["gripper_open"][:, None]], -1)
        kf = self.plan.pop(0)
        return torch.cat([kf.pose, kf.gripper_open[:, None]], -1)
