"""Helpers of the submission tests: a small non-privileged policy written into a folder, variants of it, a
results.csv to compare against."""

from __future__ import annotations

import json
import math
import textwrap
from pathlib import Path

import torch
from safetensors.torch import save_file

from ota_skill import leaderboard as lb
from ota_skill.evaluation.metrics import LOOKING, METRICS

STAY = {
    "reset": "pass",
    "observe": "return obs['extra']['camera'].clone()",
    "act": "return torch.cat([obs['extra']['tcp_pose'], obs['extra']['gripper_open'][:, None]], -1)",
}
"""Method bodies of a valid policy: look from where the camera is, stay where the tool is."""


def make_submission(folder: Path, name: str = "stay_put", tasks=("press_switch",), **methods: str) -> Path:
    """A submission folder with the `STAY` policy, its method bodies replaced by `methods`."""
    folder.mkdir(parents=True, exist_ok=True)
    bodies = {**STAY, **methods}
    code = ["import os, time", "import numpy as np", "import torch", "", "", "class Policy:",
            "    def __init__(self, weights, task):", "        self.scale, self.task = weights['scale'], task", ""]
    for method, body in bodies.items():
        args = "self" if method == "reset" else "self, obs"
        code += [f"    def {method}({args}):", textwrap.indent(textwrap.dedent(body), " " * 8), ""]
    (folder / "policy.py").write_text("\n".join(code))
    save_file({"scale": torch.ones(1)}, str(folder / "weights.safetensors"))
    (folder / "submission.json").write_text(json.dumps({
        "name": name, "authors": ["A. Tester"], "entry_point": "policy:Policy", "weights": "weights.safetensors",
        "tasks": list(tasks), "camera_set": "active", "privileged": False}))
    return folder


def edit_manifest(folder: Path, **changes) -> None:
    """Change (or, with None, remove) manifest fields."""
    path = folder / "submission.json"
    data = json.loads(path.read_text())
    for k, v in changes.items():
        if v is None:
            data.pop(k)
        else:
            data[k] = v
    path.write_text(json.dumps(data))


def results_with_a_row(path: Path) -> bytes:
    """Write a results.csv holding one valid row; its bytes."""
    summary = {**dict.fromkeys(METRICS, 0.1), **dict.fromkeys(LOOKING, math.nan), "sr": 0.5, "el": 5.0, "fi": 2.0,
               "ni": 3.0, "ef": 0.2, "to": 0.3}
    lb.upsert_rows(path, [lb.result_row(summary, method="ours", task="press_switch", seed=0, profile="smoke",
                                        episodes=1, updates=100, demos=30, device="cpu", run_id="0123456789ab",
                                        code_version="0123456789ab.ba9876543210")])
    return path.read_bytes()
