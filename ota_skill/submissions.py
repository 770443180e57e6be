"""Community submissions: a folder with a manifest, its code and safetensors weights.

``leaderboard/submissions/<name>/submission.json``::

    {"name": "my_policy", "authors": ["A. Person"], "entry_point": "policy:MyPolicy",
     "weights": "weights.safetensors", "tasks": ["open_drawer", "press_switch"],
     "camera_set": "active", "privileged": false}

``entry_point`` is ``module:Class`` inside the folder. The class is built as
``Class(weights: dict[str, torch.Tensor], task: str)`` and must implement
:class:`ota_skill.evaluate.Policy`. Weights are read by this module with safetensors (no
pickled code): a weights file that is not a safetensors file is refused, and so is any call
to ``pickle`` / ``torch.load`` while the submission's code is imported and built.
``privileged: true`` marks a policy that also reads the simulator (it then receives the
environment through ``bind(env)``); its rows say so in their notes.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import pickle
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file

from ota_skill import tasks
from ota_skill.sim.cameras import parse_camera_set

MANIFEST = "submission.json"
"""The manifest's file name inside a submission folder."""
REQUIRED = {"name": str, "authors": list, "entry_point": str, "weights": str, "tasks": list}
"""Required manifest fields and their JSON types."""
OPTIONAL = {"camera_set": (str, "active"), "privileged": (bool, False), "description": (str, "")}
"""Optional manifest fields: (type, default)."""


class SubmissionError(ValueError):
    """A submission folder that cannot be evaluated; the message says what to fix."""


@dataclass(frozen=True)
class Submission:
    """A validated submission."""

    folder: Path
    name: str
    authors: tuple[str, ...]
    entry_point: str
    weights: Path
    tasks: tuple[str, ...]
    camera_set: str
    privileged: bool
    description: str


def read_manifest(folder: str | Path) -> Submission:
    """Validate a submission folder's manifest; SubmissionError names the first problem."""
    folder = Path(folder)
    path = folder / MANIFEST
    if not path.is_file():
        raise SubmissionError(f"{folder}: no {MANIFEST}")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise SubmissionError(f"{path}: not valid JSON ({e})") from e
    if not isinstance(data, dict):
        raise SubmissionError(f"{path}: the manifest must be a JSON object")
    for key, kind in REQUIRED.items():
        if key not in data:
            raise SubmissionError(f"{path}: missing field {key!r} (required: {sorted(REQUIRED)})")
        if not isinstance(data[key], kind):
            raise SubmissionError(f"{path}: field {key!r} must be a {kind.__name__}")
    unknown = set(data) - set(REQUIRED) - set(OPTIONAL)
    if unknown:
        raise SubmissionError(f"{path}: unknown field(s) {sorted(unknown)}")
    if not re.fullmatch(r"[A-Za-z0-9_.-]+", data["name"]):
        raise SubmissionError(f"{path}: name {data['name']!r} may use letters, digits and _.- only")
    if not data["tasks"]:
        raise SubmissionError(f"{path}: 'tasks' is empty")
    for task in data["tasks"]:
        try:
            tasks.env_id(task)
        except ValueError as e:
            raise SubmissionError(f"{path}: {e}") from None
    if not re.fullmatch(r"[A-Za-z_][\w.]*:[A-Za-z_]\w*", data["entry_point"]):
        raise SubmissionError(f"{path}: entry_point {data['entry_point']!r} must look like 'module:Class'")
    extra = {k: data.get(k, default) for k, (kind, default) in OPTIONAL.items()}
    for k, (kind, _) in OPTIONAL.items():
        if not isinstance(extra[k], kind):
            raise SubmissionError(f"{path}: field {k!r} must be a {kind.__name__}")
    try:
        parse_camera_set(extra["camera_set"])
    except ValueError as e:
        raise SubmissionError(f"{path}: {e}") from None
    weights = folder / data["weights"]
    if not weights.is_file():
        raise SubmissionError(f"{path}: weights file {data['weights']!r} not found")
    return Submission(folder, data["name"], tuple(data["authors"]), data["entry_point"], weights,
                      tuple(data["tasks"]), extra["camera_set"], extra["privileged"], extra["description"])


def load_weights(path: Path) -> dict[str, torch.Tensor]:
    """Read a safetensors weights file; anything else (a pickle, a torch.save file) is refused."""
    try:
        return load_file(str(path))
    except (SafetensorError, OSError, ValueError) as e:
        raise SubmissionError(f"{path}: not a safetensors file ({e}); pickled weights are refused") from None


@contextlib.contextmanager
def no_unpickling():
    """Make pickle.load(s) and torch.load raise while submission code is imported and built."""
    def refuse(*args, **kwargs):
        raise SubmissionError("submission code tried to unpickle an object; use safetensors weights")

    saved = pickle.load, pickle.loads, torch.load
    pickle.load = pickle.loads = torch.load = refuse
    try:
        yield
    finally:
        pickle.load, pickle.loads, torch.load = saved


def build_policy(sub: Submission, task: str):
    """Import a submission's entry point and build its policy for one task."""
    if task not in sub.tasks:
        raise SubmissionError(f"submission {sub.name!r} does not declare task {task!r} (it declares {list(sub.tasks)})")
    module_name, cls_name = sub.entry_point.split(":")
    file = sub.folder / (module_name.replace(".", "/") + ".py")
    if not file.is_file():
        raise SubmissionError(f"{sub.folder}: entry point module {module_name!r} not found ({file.name})")
    weights = load_weights(sub.weights)
    with no_unpickling():
        spec = importlib.util.spec_from_file_location(f"ota_submission_{sub.name}_{module_name}", file)
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module
        spec.loader.exec_module(module)
        cls = getattr(module, cls_name, None)
        if cls is None:
            raise SubmissionError(f"{file}: no class {cls_name!r}")
        policy = cls(weights=weights, task=task)
    for method in ("reset", "observe", "act"):
        if not callable(getattr(policy, method, None)):
            raise SubmissionError(f"{sub.entry_point}: the policy has no {method}() method")
    policy.camera_set = sub.camera_set
    return policy
