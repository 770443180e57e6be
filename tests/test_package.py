"""The package as installed: data read at run time ships inside it, and a user's own method folder still works."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import zipfile
from importlib import resources
from pathlib import Path

from ota_skill.agents.methods import BASELINES_DIR, load_method

REPO = Path(__file__).resolve().parents[1]


def test_method_configs_are_package_data_and_the_top_level_folder_links_to_them():
    assert BASELINES_DIR == resources.files("ota_skill") / "baselines"
    assert (BASELINES_DIR / "ours.json").is_file()
    top = REPO / "baselines"
    assert top.is_symlink() and top.resolve() == (REPO / "ota_skill" / "baselines").resolve()


def test_the_built_wheel_holds_every_method_config(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(REPO / name, src / name)
    shutil.copytree(REPO / "ota_skill", src / "ota_skill", ignore=shutil.ignore_patterns("__pycache__"))
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "-w",
                    str(tmp_path / "dist"), str(src)], check=True)
    (wheel,) = (tmp_path / "dist").glob("ota_skill-*.whl")
    shipped = {n for n in zipfile.ZipFile(wheel).namelist() if n.startswith("ota_skill/baselines/")}
    assert shipped == {f"ota_skill/baselines/{p.name}" for p in BASELINES_DIR.glob("*.json")}


def test_a_users_own_method_folder(tmp_path):
    values = {k: v for k, v in load_method("ours").to_dict().items() if k != "name"}
    (tmp_path / "mine.json").write_text(json.dumps({**values, "description": "my variant", "width": 32}))
    (tmp_path / "mine_small.json").write_text(json.dumps({"extends": "mine", "width": 16}))
    mine, small = load_method("mine", root=tmp_path), load_method("mine_small", root=str(tmp_path))
    assert (mine.name, mine.width, small.name, small.width) == ("mine", 32, "mine_small", 16)
    assert small.description == "my variant"
