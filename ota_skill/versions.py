"""Code versions of a benchmark run: short hashes of the code its training and its evaluation ran.

Like the demos' `task_version` (which already covers the tasks, the sim layer and the recorder),
each hash is taken over the modules' syntax trees without docstrings (`demos.storage._code_only`),
so editing documentation changes no version:

- `training_version(config)`: `TRAINING_CODE` plus the resolved method config; a run directory's
  ``config.json`` records it (`train.run_config`), and `bench` retrains a run trained under another.
- `evaluation_version()`: `EVALUATION_CODE`; a change re-evaluates finished runs without retraining.
- `row_version(training)`: what a results row records, ``<training>.<evaluation>``.
"""

from __future__ import annotations

import functools
import hashlib
import json
from pathlib import Path

from ota_skill.demos.storage import _code_only

PACKAGE_ROOT = Path(__file__).resolve().parent
"""The `ota_skill` package folder, which the module lists below are relative to."""
TRAINING_CODE: tuple[str, ...] = ("agents", "train.py", "vision")
"""What a training run depends on beyond its demos: the agents, the trainer and the perception."""
EVALUATION_CODE: tuple[str, ...] = ("protocol.py", "evaluation/evaluator.py", "evaluation/metrics.py",
                                     "evaluation/visibility.py", "vision")
"""What a results row depends on beyond the trained policy: the protocol, the metrics, the target's visibility
and the ROI entropy."""
DIGITS = 12
"""Hex digits of each version."""


def source_files(parts: tuple[str, ...], root: Path | None = None) -> list[Path]:
    """The Python files of `parts` (modules or packages, relative to `root`, default `PACKAGE_ROOT`), in order."""
    root = root or PACKAGE_ROOT
    files = []
    for part in parts:
        path = root / part
        if not path.exists():
            raise FileNotFoundError(f"{path}: listed in ota_skill.versions but missing; update the list")
        files += sorted(path.rglob("*.py")) if path.is_dir() else [path]
    return files


@functools.cache
def _file_code(path: Path) -> str:
    """A file's code without docstrings, read once per process.

    As `leaderboard.rows._git_commit` does, so that an edit made while a long bench runs does not relabel the
    runs of the code that was loaded (the modules are imported before the first version is taken).
    """
    return _code_only(path.read_text())


def code_version(parts: tuple[str, ...], extra: str = "", root: Path | None = None) -> str:
    """Hash of the code of `parts` (each file by its path below `root`, default `PACKAGE_ROOT`) and of `extra`."""
    root = root or PACKAGE_ROOT
    h = hashlib.sha256()
    for path in source_files(parts, root):
        h.update(path.relative_to(root).as_posix().encode() + b"\0")
        h.update(_file_code(path).encode() + b"\0")
    h.update(extra.encode())
    return h.hexdigest()[:DIGITS]


def training_version(config: dict, root: Path | None = None) -> str:
    """Version of a training run: `TRAINING_CODE` and the resolved method config (`MethodConfig.to_dict`)."""
    return code_version(TRAINING_CODE, json.dumps(config, sort_keys=True, default=str), root)


def evaluation_version(root: Path | None = None) -> str:
    """Version of the evaluation protocol and metrics (`EVALUATION_CODE`)."""
    return code_version(EVALUATION_CODE, root=root)


def row_version(training: str | None) -> str:
    """A results row's ``code_version``: ``<training>.<evaluation>``, or ``<evaluation>`` without training."""
    evaluation = evaluation_version()
    return f"{training}.{evaluation}" if training else evaluation
