"""The hosting CI's workflows (`.github/workflows/`): each job has a timeout and calls scripts that exist; the pull
request's check runs read-only with no secret; the comment job checks out no code of the pull request. (`.ci/run`
lints them with actionlint.)"""
import re
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
WORKFLOWS = {p.name: yaml.safe_load(p.read_text()) for p in sorted((ROOT / ".github" / "workflows").glob("*.yml"))}
SCRIPT = re.compile(r"bash ((?:scripts|\.ci)/[\w./-]+)")
"""A script a `run:` step calls."""


def _on(workflow: dict) -> dict:
    """The workflow's triggers (YAML reads the key `on` as True)."""
    return workflow.get("on", workflow.get(True))


@pytest.mark.parametrize("name", sorted(WORKFLOWS))
def test_every_job_has_a_timeout_and_calls_scripts_that_exist(name):
    for job in WORKFLOWS[name]["jobs"].values():
        assert job["timeout-minutes"] <= 360
        for step in job["steps"]:
            for script in SCRIPT.findall(step.get("run", "")):
                assert (ROOT / script).is_file(), f"{name}: {script}"


def test_the_pull_request_check_is_read_only_with_no_secret():
    text = (ROOT / ".github" / "workflows" / "submission.yml").read_text()
    check = WORKFLOWS["submission.yml"]
    assert list(_on(check)) == ["pull_request"]
    assert _on(check)["pull_request"]["paths"] == ["leaderboard/submissions/**"]
    assert check["permissions"] == {"contents": "read"} and "secrets." not in text
    assert all("permissions" not in job for job in check["jobs"].values())
    assert "bash scripts/check_submissions.sh reports" in text


def test_the_comment_job_runs_after_the_check_and_checks_out_no_pull_request_code():
    comment = WORKFLOWS["submission-comment.yml"]
    assert _on(comment)["workflow_run"]["workflows"] == [WORKFLOWS["submission.yml"]["name"]]
    steps = [s for job in comment["jobs"].values() for s in job["steps"]]
    checkouts = [s for s in steps if s.get("uses", "").startswith("actions/checkout@")]
    assert [s["with"]["ref"] for s in checkouts] == ["${{ github.event.repository.default_branch }}"]
    assert not any("head" in str(s) for s in steps)


def test_pages_deploys_the_built_site_and_hidden_seeds_take_the_salt_from_a_secret():
    pages = WORKFLOWS["pages.yml"]["jobs"]
    uses = [s.get("uses", "") for job in pages.values() for s in job["steps"]]
    assert any(u.startswith("actions/upload-pages-artifact@") for u in uses)
    assert any(u.startswith("actions/deploy-pages@") for u in uses)
    hidden = WORKFLOWS["hidden-seeds.yml"]
    assert list(_on(hidden)) == ["workflow_dispatch"]
    steps = [s for job in hidden["jobs"].values() for s in job["steps"]]
    salted = [s for s in steps if "OTA_HIDDEN_SEED_SALT" in s.get("env", {})]
    assert [s["env"]["OTA_HIDDEN_SEED_SALT"] for s in salted] == ["${{ secrets.OTA_HIDDEN_SEED_SALT }}"]
    assert "bash scripts/evaluate_hidden.sh" in salted[0]["run"]
