"""Code versions: documentation edits change none, code edits change the one they touch, and the run id follows."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from ota_skill import versions
from ota_skill.agents.methods import load_method
from ota_skill.benchmark import grid

CONFIG = load_method("ours").to_dict()


def package_copy(root: Path, edit: tuple[str, str, str] | None = None) -> Path:
    """A copy of the versioned parts of the package under `root` (the demos' too: the task helpers and the sim layer
    with `DEMO_CODE`); `edit` = (file, old, new) replaces text once."""
    for part in {*versions.TRAINING_CODE, *versions.EVALUATION_CODE, *versions.DEMO_CODE, "tasks", "sim"}:
        src = versions.PACKAGE_ROOT / part
        if src.is_dir():
            shutil.copytree(src, root / part, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            (root / part).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(src, root / part)
    if edit is not None:
        file, old, new = edit
        text = (root / file).read_text()
        assert text.count(old) >= 1, f"{file} holds no {old!r}"
        (root / file).write_text(text.replace(old, new, 1))
    return root


@pytest.fixture(scope="module")
def original(tmp_path_factory) -> Path:
    return package_copy(tmp_path_factory.mktemp("original"))


def test_copies_hash_like_the_package(original):
    assert versions.training_version(CONFIG, original) == versions.training_version(CONFIG)
    assert versions.evaluation_version(original) == versions.evaluation_version()


@pytest.mark.parametrize("file, old, new", [
    ("agents/losses.py", '"""', '"""Edited: this sentence changes no code.\n\n'),  # the module docstring
    # a function docstring
    ("training/trainer.py", '    """Train `method` on `task`', '    """Trains `method` on `task`'),
    ("agents/replay.py", "\nimport", "\n# a comment\nimport"),
])
def test_documentation_edits_change_no_version(original, tmp_path, file, old, new):
    edited = package_copy(tmp_path, (file, old, new))
    assert versions.training_version(CONFIG, edited) == versions.training_version(CONFIG, original)
    assert versions.evaluation_version(edited) == versions.evaluation_version(original)


def test_a_training_code_edit_changes_the_training_version_only(original, tmp_path):
    edited = package_copy(tmp_path, ("agents/losses.py", "import torch", "import torch\nEXTRA = 1"))
    assert versions.training_version(CONFIG, edited) != versions.training_version(CONFIG, original)
    assert versions.evaluation_version(edited) == versions.evaluation_version(original)


def test_an_evaluation_code_edit_changes_the_evaluation_version_only(original, tmp_path):
    edited = package_copy(tmp_path, ("protocol.py", "MAX_STEPS = 10", "MAX_STEPS = 11"))
    assert versions.evaluation_version(edited) != versions.evaluation_version(original)
    assert versions.training_version(CONFIG, edited) == versions.training_version(CONFIG, original)


def test_a_perception_edit_changes_both_and_a_config_change_the_training_version(original, tmp_path):
    edited = package_copy(tmp_path, ("vision/voxels.py", "import torch", "import torch\nEXTRA = 1"))
    assert versions.training_version(CONFIG, edited) != versions.training_version(CONFIG, original)
    assert versions.evaluation_version(edited) != versions.evaluation_version(original)
    assert versions.training_version({**CONFIG, "width": 8}, original) != versions.training_version(CONFIG, original)


def test_a_changed_agent_file_changes_the_run_id_and_row_version(original, tmp_path, monkeypatch):
    run = grid.Run("ours", "press_switch", 0, "smoke", 1)
    before = run.run_id(), run.code_version()
    edited = package_copy(tmp_path, ("agents/network.py", "import torch", "import torch\nEXTRA = 1"))
    monkeypatch.setattr(versions, "PACKAGE_ROOT", edited)
    monkeypatch.setattr(grid, "_run_config", grid._run_config.__wrapped__)  # no per-process cache
    after = run.run_id(), run.code_version()
    assert after[0] != before[0] and after[1] != before[1]
    assert after[1].split(".")[1] == before[1].split(".")[1]  # the evaluation part stays
    monkeypatch.setattr(versions, "PACKAGE_ROOT", original)
    assert run.run_id() == before[0]


def test_a_missing_listed_module_is_an_error_that_names_the_list(tmp_path):
    with pytest.raises(FileNotFoundError, match="ota_skill.versions"):
        versions.training_version(CONFIG, tmp_path)
