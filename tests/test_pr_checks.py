"""The pull request's check of submissions (`scripts/check_submissions.sh`, which `.github/workflows/submission.yml`
runs): the committed examples report valid, a copy whose `act` returns NaN reports invalid, and neither touches the
leaderboard's files."""
import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted(p.parent for p in (ROOT / "leaderboard" / "submissions").glob("*/submission.json"))
NAN_ACT = '''

_act = TrainedRun.act


def _nan_act(self, obs):
    """The trained action, every value NaN."""
    return _act(self, obs) * float("nan")


TrainedRun.act = _nan_act
'''
"""Appended to the exported run's policy.py: its act() returns NaN."""


def _status() -> str:
    """What git says has changed under leaderboard/ (new files included)."""
    return subprocess.run(["git", "status", "--porcelain", "--untracked-files=all", "--", "leaderboard"], cwd=ROOT,
                          capture_output=True, text=True, check=True).stdout


def _broken_copy(tmp: Path) -> Path:
    """A copy of the exported example whose act() returns NaN, under its own name."""
    folder = tmp / "nan_act"
    shutil.copytree(ROOT / "leaderboard" / "submissions" / "c2f_front_quick_export", folder,
                    ignore=shutil.ignore_patterns("__pycache__"))
    manifest = json.loads((folder / "submission.json").read_text())
    (folder / "submission.json").write_text(json.dumps({**manifest, "name": "nan_act"}, indent=2))
    with (folder / "policy.py").open("a") as f:
        f.write(NAN_ACT)
    return folder


@pytest.mark.slow
def test_the_examples_report_valid_and_a_nan_act_invalid_and_results_stay(tmp_path):
    watched = [ROOT / "leaderboard" / n for n in ("results.csv", "viewpoints.csv", "LEADERBOARD.md")]
    before, status = [p.read_bytes() for p in watched], _status()
    out = tmp_path / "reports"
    broken = _broken_copy(tmp_path)
    done = subprocess.run(["bash", str(ROOT / "scripts" / "check_submissions.sh"), str(out), *map(str, EXAMPLES),
                           str(broken)], cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert done.returncode == 1, done.stderr[-3000:]
    assert (out / "verdict").read_text().strip() == "invalid"
    for folder in EXAMPLES:
        text = (out / f"{folder.name}.md").read_text()
        assert text.startswith(f"## Submission `{folder.name}`: valid"), text
        assert "| Task | Episodes | SR |" in text
    bad = (out / "nan_act.md").read_text()
    assert bad.startswith("## Submission `nan_act`: invalid") and "NaN" in bad and "Not run" in bad
    report = (out / "report.md").read_text()
    assert all(f"## Submission `{f.name}`" in report for f in [*EXAMPLES, broken])
    assert [p.read_bytes() for p in watched] == before
    assert _status() == status


def test_no_changed_folder_reports_so_and_passes(tmp_path):
    done = subprocess.run(["bash", str(ROOT / "scripts" / "check_submissions.sh"), str(tmp_path)], cwd=ROOT,
                          env={**os.environ, "BASE": "HEAD"},
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "verdict").read_text().strip() == "valid"
    assert "No submission folder" in (tmp_path / "report.md").read_text()
