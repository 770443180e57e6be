"""`export`: a trained run directory packaged as a non-privileged submission folder.

The folder gets the run's greedy weights (the online networks of its last checkpoint) as
``weights.safetensors``, ``run.json`` (the run's resolved method config, task, seed, profile and
updates) and a small ``policy.py`` (`POLICY_CODE`) that rebuilds the policy through the package's public
API (`ota_skill.agents.methods.MethodConfig`, `ota_skill.agents.stack.Stack` and `TrainedPolicy`), as
`ota_skill.agents.stack.load_policy` does; then the manifest: one task, the run's camera set, not privileged, and of
the metadata what the run records (``demos``, ``training_budget``; add ``paper``, ``code``, ``compute`` and
``license`` by hand).
The folder is written beside its final place and renamed there, so nothing half-written is left.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

from safetensors.torch import save_file

from ota_skill.agents.checkpoint import CHECKPOINT, read_checkpoint
from ota_skill.submissions.errors import SubmissionError
from ota_skill.submissions.manifest import MANIFEST, read_manifest, taken
from ota_skill.utils.files import atomic_write_text

POLICY_CODE = '''"""An ota-skill training run exported as a submission (`python3 -m ota_skill.submissions export`).

It rebuilds the run's greedy policy from `run.json` (the resolved method config) and the weights, as
`ota_skill.agents.stack.load_policy` does, on the CPU.
"""

import json
from pathlib import Path

from ota_skill.agents.methods import MethodConfig
from ota_skill.agents.stack import Stack, TrainedPolicy

RUN = json.loads((Path(__file__).parent / "run.json").read_text())
"""The exported run: its method config, task, method, seed, profile and updates."""


class TrainedRun(TrainedPolicy):
    """The run's greedy policy (both Q-attention layers, no learning)."""

    def __init__(self, weights: dict, task: str):
        if task != RUN["task"]:
            raise ValueError(f"this run was trained on {RUN['task']!r}, not {task!r}")
        stack = Stack(MethodConfig.from_dict(RUN["config"]))
        stack.build(training=False, device="cpu")
        stack.load_state_dict(weights)
        super().__init__(stack, {k: RUN[k] for k in ("task", "method", "seed", "profile", "updates")})
'''
"""The exported folder's ``policy.py``."""
ONLINE = ".online."
"""What the names of a checkpoint's greedy (online) network tensors contain."""


def export(run_dir: str | Path, folder: str | Path, name: str | None = None,
           authors: list[str] | None = None) -> Path:
    """Package a finished training run as a submission folder (which must not exist yet); returns it."""
    run_dir, folder = Path(run_dir), Path(folder)
    if not (run_dir / "config.json").is_file() or not (run_dir / CHECKPOINT).is_file():
        raise SubmissionError(f"{run_dir}: no config.json and {CHECKPOINT}; pass a run directory that "
                              f"ota_skill.train wrote (runs/<profile>/<task>/<method>/seed<k>)")
    if folder.exists():
        raise SubmissionError(f"{folder} exists; export into a new folder")
    name = name or folder.name
    if taken(name):
        raise SubmissionError(f"name {name!r} is taken by the project's own methods; pass --name")
    config = json.loads((run_dir / "config.json").read_text())
    tensors, meta = read_checkpoint(run_dir)
    if not meta.get("finished"):
        raise SubmissionError(f"{run_dir}: the run has not finished training; finish it (ota_skill.train --resume)")
    weights = {k: v.contiguous() for k, v in tensors.items() if ONLINE in k}
    camera_set = config["config"]["camera_set"]
    folder.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(dir=folder.parent, prefix=f".{folder.name}."))
    try:
        save_file(weights, str(staging / "weights.safetensors"))
        run = {k: config[k] for k in ("task", "method", "seed", "profile", "config")} | {"updates": meta["updates"]}
        atomic_write_text(staging / "run.json", json.dumps(run, indent=1, sort_keys=True) + "\n")
        atomic_write_text(staging / "policy.py", POLICY_CODE)
        manifest = {"name": name, "authors": authors or ["ota-skill export"], "entry_point": "policy:TrainedRun",
                    "weights": "weights.safetensors", "tasks": [config["task"]], "camera_set": camera_set,
                    "privileged": False,
                    "description": f"{config['method']} trained on {config['task']} (profile {config['profile']}, "
                                   f"seed {config['seed']}, {meta['updates']} updates), exported by "
                                   f"python3 -m ota_skill.submissions export.",
                    "demos": config["config"]["demos"],
                    "training_budget": f"{meta['updates']} updates, batch {config['config']['batch_size']} "
                                       f"(profile {config['profile']}), 1 seed"}
        atomic_write_text(staging / MANIFEST, json.dumps(manifest, indent=2) + "\n")
        read_manifest(staging)
        os.chmod(staging / "weights.safetensors", 0o644)
        os.chmod(staging, 0o755)
        staging.rename(folder)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return folder
