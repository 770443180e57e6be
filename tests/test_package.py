"""The package as installed: data read at run time ships inside it, and a user's own method folder still works."""

from __future__ import annotations

import json
import os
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


def _python(code: str, cwd: Path) -> subprocess.CompletedProcess:
    """Run code in a fresh interpreter that finds this checkout's ota_skill (and has imported nothing)."""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run([sys.executable, "-W", "always", "-c", code], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)


_SAME_BUT_ENTRY = """
import dataclasses
def same(spec):
    return dataclasses.replace(spec, entry_point=None, vector_entry_point=None,
                               additional_wrappers=tuple(spec.additional_wrappers))
"""


def test_import_ota_skill_registers_every_id_cheaply_as_maniskill_would(tmp_path):
    code = _SAME_BUT_ENTRY + """
import sys, gymnasium, ota_skill
from ota_skill.names import ENV_IDS
from ota_skill.registration import is_placeholder
placeholders = {i: gymnasium.spec(i) for i in ENV_IDS.values()}
assert all(is_placeholder(s) for s in placeholders.values())
heavy = [m for m in ("mani_skill", "sapien", "torch") if m in sys.modules]
assert not heavy, f"import ota_skill loaded {heavy}"
import ota_skill.tasks as tasks
assert ENV_IDS == tasks.TASK_IDS, (ENV_IDS, tasks.TASK_IDS)
for i, placeholder in placeholders.items():
    real = gymnasium.spec(i)
    assert not is_placeholder(real) and same(real) == same(placeholder), (real, placeholder)
print("ok")
"""
    proc = _python(code, tmp_path)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr
    assert "Overriding environment" not in proc.stderr


def test_gymnasium_make_with_the_module_prefix_in_a_fresh_process(tmp_path):
    code = _SAME_BUT_ENTRY + """
import gymnasium
env = gymnasium.make("ota_skill:OTA-PressSwitch-v1", render_backend="cpu", obs_mode="state_dict")
obs, _ = env.reset(seed=0)
import ota_skill.tasks as tasks
again = gymnasium.make("OTA-PressSwitch-v1", render_backend="cpu", obs_mode="state_dict")
assert type(env.unwrapped) is type(again.unwrapped) is tasks.env_class("press_switch")
assert str(env) == str(again) and same(env.unwrapped.spec) == same(again.unwrapped.spec), (env, again)
print(tuple(obs["extra"]["tcp_pose"].shape))
"""
    proc = _python(code, tmp_path)
    assert proc.returncode == 0 and proc.stdout.strip().endswith("(1, 7)"), proc.stderr
    assert "Overriding environment" not in proc.stderr


# -- the layout ----------------------------------------------------------------------------------------
PACKAGE = REPO / "ota_skill"
MAX_LOOSE_MODULES = 8
"""Modules at the top of the package besides `__init__` / `__main__` (issue 24): the commands and what all share."""
MAX_MODULE_LINES = 400


def _module_name(path: Path) -> str:
    parts = path.relative_to(REPO).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph() -> dict[str, dict[str, bool]]:
    """Package module -> the package modules it imports (anywhere in it, functions included) -> whether only under
    ``if TYPE_CHECKING:``."""
    import ast

    modules = {_module_name(p): p for p in PACKAGE.rglob("*.py")}

    def target(name: str) -> str | None:
        while name and name not in modules:
            name = name.rpartition(".")[0]
        return name or None

    graph: dict[str, dict[str, bool]] = {}
    for name, path in modules.items():
        tree = ast.parse(path.read_text())
        typing_only = {id(n) for node in ast.walk(tree) if isinstance(node, ast.If)
                       and "TYPE_CHECKING" in ast.unparse(node.test) for b in node.body for n in ast.walk(b)}
        here = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                imported = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = ".".join(here[:len(here) - node.level + 1] + [node.module or ""]).strip(".") if node.level \
                    else node.module
                imported = [f"{base}.{a.name}" for a in node.names]
            else:
                continue
            for t in filter(None, map(target, imported)):
                if t != name:
                    edges = graph.setdefault(name, {})
                    edges[t] = edges.get(t, True) and id(node) in typing_only
    return graph


def circles(graph: dict[str, dict[str, bool]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph.get(v, {}):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = [stack.pop()]
            while component[-1] != v:
                component.append(stack.pop())
            if len(component) > 1:
                found.append(sorted(component))

    for v in list(graph):
        if v not in index:
            visit(v)
    return found


def test_at_most_one_import_circle_and_it_is_for_type_checking_only():
    graph = import_graph()
    found = circles(graph)
    assert len(found) <= 1, found
    for component in found:
        inner = [(a, b) for a in component for b, typing_only in graph[a].items() if b in component and typing_only]
        assert inner, f"{component}: a circle of run-time imports"


def test_few_loose_modules_and_none_too_long():
    loose = sorted(p.name for p in PACKAGE.glob("*.py") if p.name not in ("__init__.py", "__main__.py"))
    assert len(loose) <= MAX_LOOSE_MODULES, loose
    long = {str(p.relative_to(REPO)): n for p in PACKAGE.rglob("*.py") if (n := len(p.read_text().splitlines()))
            > MAX_MODULE_LINES}
    assert not long, long


def test_evaluating_a_run_loads_no_training_code():
    # main imports what it evaluates with after parsing; a run directory without config.json stops it right after
    proc = _python("import sys\nfrom ota_skill.evaluate import main\ntry:\n    main(['--run', '/nonexistent'])\n"
                   "except SystemExit:\n    pass\nassert 'ota_skill.agents.stack' in sys.modules\n"
                   "print(sorted(m for m in sys.modules if m.startswith('ota_skill.training.')))", REPO)
    assert proc.returncode == 0 and proc.stdout.strip() == "[]", (proc.stdout, proc.stderr)
