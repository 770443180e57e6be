"""Code versions: short hashes of the code a task's demos, a training run and an evaluation ran.

Each hash is taken over the modules' syntax trees without docstrings (`code_only`), so editing documentation
changes no version; this module imports nothing of the package, so every layer can ask it:

- `task_version(env_cls)`: the code behind a task's demos (`DEMO_CODE`: its module, the shared task helpers,
  the recorder, the collection and the sim layer); the demo cache is keyed by it (`ota_skill.demos`).
- `training_version(config)`: `TRAINING_CODE` plus the resolved method config; a run directory's
  ``config.json`` records it (`training.config.run_config`), and `bench` retrains a run trained under another.
- `evaluation_version()`: `EVALUATION_CODE`; a change re-evaluates finished runs without retraining.
- `row_version(training)`: what a results row records, ``<training>.<evaluation>``.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import inspect
import json
from pathlib import Path

PACKAGE_ROOT = Path(__file__).resolve().parent
"""The `ota_skill` package folder, which the module lists below are relative to."""
TRAINING_CODE: tuple[str, ...] = ("agents", "training/trainer.py", "training/config.py", "training/envs.py",
                                   "training/demo_replay.py", "training/log.py", "training/accuracy.py", "vision")
"""What a training run depends on beyond its demos: the agents, the training modules (not `training.profiles`: a
profile's effect is in the resolved config) and the perception."""
EVALUATION_CODE: tuple[str, ...] = ("protocol.py", "evaluation/evaluator.py", "evaluation/metrics.py",
                                     "evaluation/visibility.py", "vision")
"""What a results row depends on beyond the trained policy: the protocol, the metrics, the target's visibility
and the ROI entropy."""
DEMO_CODE: tuple[str, ...] = ("demos/record.py", "demos/collection.py")
"""Beside a task's module, its shared helpers (``tasks/_*.py``) and the sim layer (``sim/*.py``), what its demos
depend on: the recorder and the collection (one env per seed)."""
DIGITS = 12
"""Hex digits of each version (the demos' `task_version` too)."""


def code_only(source: str) -> str:
    """The syntax tree of a module without its string statements (docstrings), as text."""
    tree = ast.parse(source)
    for node in ast.walk(tree):
        if isinstance(getattr(node, "body", None), list):
            node.body = [b for b in node.body if not (isinstance(b, ast.Expr) and isinstance(b.value, ast.Constant)
                                                      and isinstance(b.value.value, str))] or [ast.Pass()]
    return ast.dump(tree)


def task_version(env_cls: type) -> str:
    """Short hash of the code that determines a task's demos: its module, the task helpers it may share
    (``ota_skill/tasks/_*.py``, e.g. the grill of both meat tasks), the recorder and the collection (`DEMO_CODE`)
    and the sim layer.

    The files are read afresh at every call, and only their code counts (not their paths): moving a file, or
    editing documentation, does not invalidate cached demos.
    """
    sources = [Path(inspect.getsourcefile(env_cls)), *(PACKAGE_ROOT / part for part in DEMO_CODE)]
    sources += sorted((PACKAGE_ROOT / "tasks").glob("_[!_]*.py"))
    sources += sorted((PACKAGE_ROOT / "sim").glob("*.py"))
    h = hashlib.sha256()
    for path in sources:
        h.update(code_only(path.read_text()).encode())
    return h.hexdigest()[:DIGITS]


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

    As `leaderboard.csv_rows._git_commit` does, so that an edit made while a long bench runs does not relabel the
    runs of the code that was loaded (the modules are imported before the first version is taken).
    """
    return code_only(path.read_text())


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
