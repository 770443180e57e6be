"""A trained run exported as a submission acts as the run itself, in its own process, on the same seeds."""

import json

import pytest

from ota_skill.agents.stack import load_policy
from ota_skill.evaluation.evaluator import evaluate
from ota_skill.submissions import SubmissionError, build_policy, read_manifest
from ota_skill.submissions.export import export
from ota_skill.training.trainer import train

TASK = "press_switch"


@pytest.fixture(scope="module")
def c2f_run(tmp_path_factory):
    """One smoke run of C2F (front)."""
    return train(TASK, "c2f_front", 0, "smoke", tmp_path_factory.mktemp("c2f") / "run", progress=False)


def test_an_exported_run_evaluates_as_the_run_itself(c2f_run, tmp_path, make_env):
    folder = export(c2f_run, tmp_path / "c2f_front_export", name="c2f_smoke_export")
    sub = read_manifest(folder)
    assert (sub.name, sub.tasks, sub.camera_set, sub.privileged) == ("c2f_smoke_export", (TASK,), "front", False)
    assert json.loads((folder / "run.json").read_text())["method"] == "c2f_front"
    metadata = dict(sub.metadata)  # what the run records; paper, code, compute and licence are the submitter's
    assert set(metadata) == {"demos", "training_budget"} and metadata["training_budget"].startswith("6 updates")
    assert metadata["demos"] == json.loads((c2f_run / "config.json").read_text())["config"]["demos"]
    env = make_env(TASK, camera_set="front", render_backend="cpu")
    own = evaluate(load_policy(c2f_run, "cpu"), TASK, 0, 2, env=env)
    policy = build_policy(sub, TASK, env=env)
    try:
        policy.bind(env)
        exported = evaluate(policy, TASK, 0, 2, env=env)
    finally:
        policy.close()
    assert [r.targets for r in exported] == [r.targets for r in own]
    assert [r.success for r in exported] == [r.success for r in own]


def test_export_refuses_what_it_cannot_package(c2f_run, tmp_path):
    with pytest.raises(SubmissionError, match="no config.json"):
        export(tmp_path, tmp_path / "out")
    (tmp_path / "taken").mkdir()
    with pytest.raises(SubmissionError, match="exists; export into a new folder"):
        export(c2f_run, tmp_path / "taken")
    with pytest.raises(SubmissionError, match="taken by the project's own methods"):
        export(c2f_run, tmp_path / "out", name="c2f_front")
    assert not (tmp_path / "out").exists() and not list(tmp_path.glob(".out.*"))
