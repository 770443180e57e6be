"""The command lines: one console script per entry point, each the same `main` as its ``python3 -m`` module, a help
text on every flag, a ``--help`` that loads neither the simulator nor torch, pandas or Ray, and a usage line named as
the command was called."""

from __future__ import annotations

import argparse
import importlib
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from ota_skill.utils.cli import SCRIPTS, prog

REPO = Path(__file__).resolve().parents[1]
HEAVY = ("torch", "mani_skill", "sapien", "pandas", "ray", "matplotlib")
"""What ``--help`` must not import (seconds each; the issue's budget for ``--help`` is one)."""


def _entry_points() -> dict[str, str]:
    """Console script -> `module:function`, from pyproject.toml."""
    return tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["scripts"]


def _main(script: str):
    """The function a console script runs."""
    module, function = _entry_points()[script].split(":")
    return getattr(importlib.import_module(module), function)


def test_every_module_command_has_a_console_script_running_its_main():
    scripts = _entry_points()
    assert set(scripts) == set(SCRIPTS) and len(scripts) >= 4
    for script, module in SCRIPTS.items():
        target = scripts[script].split(":")[0]
        runs = module if target == module else target.removesuffix(".__main__").removesuffix(".cli")
        assert runs == module, (script, scripts[script], module)
        main_module = f"{module}.__main__" if (REPO / module.replace(".", "/") / "__main__.py").exists() else module
        source = (REPO / (main_module.replace(".", "/") + ".py")).read_text()
        assert "main" in source, main_module  # `python3 -m` runs the same main


class _Parsed(Exception):
    """Raised in place of parsing, with the parser that was about to parse."""


def _parser_of(script: str, monkeypatch) -> argparse.ArgumentParser:
    """The parser a command's main builds, caught as it starts parsing (whatever shape the module gives it)."""

    def catch(self, args=None, namespace=None):
        raise _Parsed(self)

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", catch)
    with pytest.raises(_Parsed) as caught:
        _main(script)([])
    return caught.value.args[0]


def _flags(parser: argparse.ArgumentParser, path: str):
    """(where, action) for every action of the parser and its subcommands' parsers."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _flags(sub, f"{path} {name}")
        elif not isinstance(action, argparse._HelpAction):
            yield path, action


@pytest.mark.parametrize("script", sorted(SCRIPTS))
def test_every_flag_has_a_help_text(script, monkeypatch):
    missing = [f"{where}: {action.option_strings or action.dest}" for where, action in
               _flags(_parser_of(script, monkeypatch), script) if not action.help]
    assert not missing, missing  # argparse.SUPPRESS (a hidden flag) is a help text


@pytest.mark.parametrize("script", sorted(SCRIPTS))
def test_help_loads_nothing_heavy(script):
    code = (f"import runpy, sys\nsys.argv = ['{script}', '--help']\ntry:\n"
            f"    runpy.run_module('{SCRIPTS[script]}', run_name='__main__')\nexcept SystemExit as e:\n"
            f"    assert e.code == 0, e.code\n"
            f"print('heavy:', sorted(m for m in {HEAVY!r} if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(REPO)})
    assert proc.returncode == 0, proc.stderr
    assert f"usage: {script}" in proc.stdout and proc.stdout.strip().endswith("heavy: []"), proc.stdout[-300:]


def test_the_usage_line_names_the_command_as_called(monkeypatch):
    monkeypatch.setattr(sys, "argv", ["/venv/bin/ota-bench"])
    assert prog("ota_skill.bench") == "ota-bench"
    monkeypatch.setattr(sys, "argv", ["/repo/ota_skill/bench.py"])
    assert prog("ota_skill.bench") == "python3 -m ota_skill.bench"
    monkeypatch.setattr(sys, "argv", ["/venv/bin/ota-train"])
    assert prog("ota_skill.bench") == "python3 -m ota_skill.bench"  # another command's name is not this one's


def test_the_submission_limits_help_states_the_defaults(monkeypatch):
    from ota_skill.submissions import Limits
    validate = _parser_of("ota-submissions", monkeypatch)._subparsers._group_actions[0].choices["validate"]
    helps = {a.dest: a.help for a in validate._actions}
    defaults = Limits()
    for field in ("step_seconds", "episode_seconds", "memory_gb"):
        assert helps[field].endswith(f"(default: Limits.{field}, {getattr(defaults, field):g})"), helps[field]


def test_the_generated_docs_exist_and_hold_tables():
    from ota_skill.leaderboard.cli import GENERATED_DOCS
    for name in GENERATED_DOCS:
        assert "<!-- table: " in (REPO / name).read_text(), name
