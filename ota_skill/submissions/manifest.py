"""A submission folder's manifest, read and checked without running any of its code.

``leaderboard/submissions/<name>/submission.json``::

    {"name": "my_policy", "authors": ["A. Person"], "entry_point": "policy:MyPolicy",
     "weights": "weights.safetensors", "tasks": ["open_drawer", "press_switch"],
     "camera_set": "active", "privileged": false, "observations": []}

``entry_point`` is ``module:Class`` inside the folder. The name may not be one the project's own
runs use (`names.KNOWN_METHODS`, their display names) nor end in `HIDDEN_SUFFIX`. ``observations``
declares what a non-privileged policy sees beyond the default (`contract.OBSERVATION_EXTRAS`);
``privileged: true`` marks a policy that reads the simulator. The optional `METADATA` fields (``paper``,
``code``, ``demos``, ``training_budget``, ``compute``, ``license``) say what the submission is and what it
cost; nothing reads them but the leaderboard, which shows them. `fingerprint` hashes the manifest, every
file of the folder (code, weights, any data its code reads; not ``__pycache__``): what a submission's run id
stands for.
"""

from __future__ import annotations

import hashlib
import json
import re
from dataclasses import dataclass
from pathlib import Path

from ota_skill.names import KNOWN_METHODS, TASKS, paper_name
from ota_skill.submissions.contract import OBSERVATION_EXTRAS
from ota_skill.submissions.errors import SubmissionError

MANIFEST = "submission.json"
"""The manifest's file name inside a submission folder."""
REQUIRED = {"name": str, "authors": list, "entry_point": str, "weights": str, "tasks": list}
"""Required manifest fields and their JSON types."""
OPTIONAL = {"camera_set": (str, "active"), "privileged": (bool, False), "description": (str, ""),
            "observations": (list, [])}
"""Optional manifest fields: (type, default)."""
METADATA: dict[str, tuple[type, str]] = {
    "paper": (str, "the paper (or preprint) that describes the method: a URL or a citation"),
    "code": (str, "where the training code is: a URL"),
    "demos": (int, "demonstrations per task used in training (0: none)"),
    "training_budget": (str, "what training took, e.g. '40,000 updates, batch 128, 3 seeds per task'"),
    "compute": (str, "what it trained on, e.g. '1 NVIDIA RTX 4090, 6 h per task'"),
    "license": (str, "the licence of the code and weights, as an SPDX id, e.g. 'MIT'"),
}
"""Optional metadata fields: (JSON type, meaning). Shown on the leaderboard, checked for their type only."""
HIDDEN_SUFFIX = ".hidden"
"""Suffix of the method name of a submission's rows evaluated on a hidden seed set (`seeds`)."""


@dataclass(frozen=True)
class Submission:
    """A submission whose manifest passed `read_manifest`."""

    folder: Path
    name: str
    authors: tuple[str, ...]
    entry_point: str
    weights: Path
    tasks: tuple[str, ...]
    camera_set: str
    privileged: bool
    description: str
    observations: tuple[str, ...]
    metadata: tuple[tuple[str, str | int], ...] = ()
    """The `METADATA` fields the manifest gives, as (field, value) in `METADATA`'s order."""

    @property
    def module_file(self) -> Path:
        """The Python file of the entry point's module."""
        return self.folder / (self.entry_point.split(":")[0].replace(".", "/") + ".py")


def unknown_tasks(names, declared=TASKS) -> str:
    """The error text for task names not in `declared`, listing the valid ones ('' when all are known)."""
    bad = [t for t in names if t not in declared]
    return f"unknown task(s) {bad}: use one of {list(declared)}" if bad else ""


def taken(name: str) -> bool:
    """Whether a submission name is the project's own (a baseline, an ablation, their display names)."""
    own = {m.lower() for m in KNOWN_METHODS} | {n.lower() for n in paper_name.values()}
    return name.lower() in own or name.lower().endswith(HIDDEN_SUFFIX)


def read_manifest(folder: str | Path) -> Submission:
    """Validate a submission folder's manifest; SubmissionError names the first problem and its fix."""
    from ota_skill.sim.cameras import parse_camera_set
    folder = Path(folder)
    path = folder / MANIFEST
    if not path.is_file():
        raise SubmissionError(f"{folder}: no {MANIFEST}; see docs/leaderboard.md, 'Submitting a policy'")
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise SubmissionError(f"{path}: not valid JSON ({e})") from None
    if not isinstance(data, dict):
        raise SubmissionError(f"{path}: the manifest must be a JSON object")
    for key, kind in REQUIRED.items():
        if key not in data:
            raise SubmissionError(f"{path}: missing field {key!r} (required: {sorted(REQUIRED)})")
        if not isinstance(data[key], kind):
            raise SubmissionError(f"{path}: field {key!r} must be a {kind.__name__}")
    unknown = set(data) - set(REQUIRED) - set(OPTIONAL) - set(METADATA)
    if unknown:
        raise SubmissionError(f"{path}: unknown field(s) {sorted(unknown)} "
                              f"(known: {sorted(REQUIRED | OPTIONAL | METADATA)})")
    for key, (kind, meaning) in METADATA.items():
        value = data.get(key)
        if value is not None and (not isinstance(value, kind) or isinstance(value, bool)
                                  or (kind is int and value < 0)):
            raise SubmissionError(f"{path}: field {key!r} must be a {'count >= 0' if kind is int else kind.__name__}: "
                                  f"{meaning}")
    if not re.fullmatch(r"[A-Za-z0-9_.-]+", data["name"]):
        raise SubmissionError(f"{path}: name {data['name']!r} may use letters, digits and _.- only")
    if taken(data["name"]):
        raise SubmissionError(f"{path}: name {data['name']!r} is taken by the project's own methods "
                              f"(or ends in {HIDDEN_SUFFIX!r}); pick another")
    if not data["tasks"]:
        raise SubmissionError(f"{path}: 'tasks' is empty; list the tasks to evaluate, from {list(TASKS)}")
    if problem := unknown_tasks(data["tasks"]):
        raise SubmissionError(f"{path}: {problem}")
    if not re.fullmatch(r"[A-Za-z_][\w.]*:[A-Za-z_]\w*", data["entry_point"]):
        raise SubmissionError(f"{path}: entry_point {data['entry_point']!r} must look like 'module:Class'")
    extra = {k: data.get(k, default) for k, (kind, default) in OPTIONAL.items()}
    for k, (kind, _) in OPTIONAL.items():
        if not isinstance(extra[k], kind):
            raise SubmissionError(f"{path}: field {k!r} must be a {kind.__name__}")
    if bad := [o for o in extra["observations"] if o not in OBSERVATION_EXTRAS]:
        raise SubmissionError(f"{path}: observations {bad} cannot be declared; use some of {list(OBSERVATION_EXTRAS)}")
    try:
        parse_camera_set(extra["camera_set"])
    except ValueError as e:
        raise SubmissionError(f"{path}: {e}") from None
    weights = folder / data["weights"]
    if not weights.is_file():
        raise SubmissionError(f"{path}: weights file {data['weights']!r} not found in {folder}")
    sub = Submission(folder, data["name"], tuple(data["authors"]), data["entry_point"], weights,
                     tuple(data["tasks"]), extra["camera_set"], extra["privileged"], extra["description"],
                     tuple(extra["observations"]), tuple((k, data[k]) for k in METADATA if data.get(k) is not None))
    if not sub.module_file.is_file():
        raise SubmissionError(f"{path}: entry point module {data['entry_point'].split(':')[0]!r} not found "
                              f"({sub.module_file.relative_to(folder)})")
    return sub


def fingerprint(sub: Submission) -> str:
    """Hash of every file of the folder (by relative path): the manifest, the code, the weights, their data."""
    h = hashlib.sha256()
    files = sorted(p for p in sub.folder.rglob("*") if p.is_file() and "__pycache__" not in p.parts)
    for path in files:
        h.update(path.relative_to(sub.folder).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()
