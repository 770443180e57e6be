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


FAKE_GH = """#!/usr/bin/env bash
# records each call; lists the comment $FAKE_EXISTING (if set) as the report's
echo "gh $*" >> "$FAKE_LOG"
for a in "$@"; do [[ $a == body=@* ]] && cat "${a#body=@}" >> "$FAKE_LOG"; done
[[ $* == *--paginate* && -n ${FAKE_EXISTING:-} ]] && echo "$FAKE_EXISTING"
exit 0
"""
"""A stand-in for the gh command: what `comment_submission.sh` asks of GitHub, written to $FAKE_LOG."""


def _comment(tmp: Path, pr: str, verdict: str, existing: str = "") -> tuple[int, str]:
    """Run comment_submission.sh on an artifact of `pr`, `verdict` and a report, with the fake gh; (status, log)."""
    (tmp / "gh").write_text(FAKE_GH)
    (tmp / "gh").chmod(0o755)
    art = tmp / "artifact"
    art.mkdir(exist_ok=True)
    (art / "pr-number").write_text(pr + "\n")
    (art / "verdict").write_text(verdict + "\n")
    (art / "report.md").write_text("## Submission `x`: " + verdict + "\n")
    log = tmp / "log"
    log.write_text("")
    env = {**os.environ, "GH": str(tmp / "gh"), "GH_REPO": "o/r", "FAKE_LOG": str(log), "FAKE_EXISTING": existing}
    done = subprocess.run(["bash", str(ROOT / "scripts" / "comment_submission.sh"), str(art)], env=env,
                          capture_output=True, text=True, timeout=60)
    return done.returncode, log.read_text()


def test_the_comment_is_posted_once_then_updated_with_its_label(tmp_path):
    status, log = _comment(tmp_path, "7", "valid")
    assert status == 0
    assert "gh api -X POST repos/o/r/issues/7/comments" in log and "<!-- ota-submission-report -->" in log
    assert "--add-label submission-valid --remove-label submission-invalid" in log
    status, log = _comment(tmp_path, "7", "invalid", existing="42")
    assert status == 0
    assert "gh api -X PATCH repos/o/r/issues/comments/42" in log and "POST" not in log
    assert "--add-label submission-invalid --remove-label submission-valid" in log


def test_the_comment_refuses_an_artifact_that_names_no_pull_request_number(tmp_path):
    status, log = _comment(tmp_path, "7; echo pwned", "valid")
    assert status == 1 and "pwned" not in log and "POST" not in log
    status, log = _comment(tmp_path, "8", "valid; rm -rf /")
    assert status == 0 and "--add-label submission-invalid" in log


@pytest.mark.parametrize(("name", "salt", "error"), [
    ("scripted_waypoints", "", "OTA_HIDDEN_SEED_SALT is not set"),
    ("../results.csv", "s", "bad submission name"),
    ("no_such_submission", "s", "no leaderboard/submissions/no_such_submission/submission.json"),
])
def test_the_hidden_seed_evaluation_refuses_before_running_anything(name, salt, error):
    env = {k: v for k, v in os.environ.items() if k != "OTA_HIDDEN_SEED_SALT"} | ({"OTA_HIDDEN_SEED_SALT": salt}
                                                                                  if salt else {})
    done = subprocess.run(["bash", str(ROOT / "scripts" / "evaluate_hidden.sh"), name], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and error in done.stderr
