"""Community submissions: the example validates and evaluates end to end; malformed manifests, pickles and broken
variants are refused; the command line explains itself."""

import pickle
import shutil
from pathlib import Path

import imageio_ffmpeg
import pytest
import torch

from ota_skill.bench import main as bench_main
from ota_skill.evaluation import episodes
from ota_skill.leaderboard import read_results
from ota_skill.submissions import SubmissionError, build_policy, read_manifest
from ota_skill.submissions.__main__ import main as submissions_main
from tests.submission_kit import edit_manifest, make_submission

EXAMPLE = Path(__file__).parents[1] / "leaderboard" / "submissions" / "scripted_waypoints"
EXPORTED = EXAMPLE.with_name("c2f_front_quick_export")
"""The second example: a quick run of C2F (front) on press_switch, exported (`submissions export`)."""


@pytest.fixture
def sub(tmp_path):
    folder = tmp_path / "sub"
    shutil.copytree(EXAMPLE, folder)
    return folder


@pytest.mark.parametrize("changes, message", [
    (dict(entry_point=None), "missing field 'entry_point'"),
    (dict(tasks=["stack_blocks"]), r"unknown task\(s\) \['stack_blocks'\]: use one of \['basketball_in_hoop'"),
    (dict(tasks=[]), "'tasks' is empty"),
    (dict(observations=["state"]), r"observations \['state'\] cannot be declared; use some of \['segmentation'\]"),
    (dict(name="ours"), "taken by the project's own methods"),
    (dict(entry_point="policy"), "module:Class"),
    (dict(weights="nope.safetensors"), "not found"),
    (dict(camera_set="left_shoulder"), "unknown camera set"),
    (dict(colour="red"), "unknown field"),
    (dict(demos="30"), "field 'demos' must be a count >= 0: demonstrations per task"),
    (dict(demos=-1), "field 'demos' must be a count >= 0"),
    (dict(demos=True), "field 'demos' must be a count >= 0"),
    (dict(license=["MIT"]), "field 'license' must be a str: the licence"),
])
def test_malformed_manifests_fail_with_clear_messages(sub, changes, message):
    edit_manifest(sub, **changes)
    with pytest.raises(SubmissionError, match=message):
        read_manifest(sub)


def test_bad_entry_point_class_is_reported(sub):
    edit_manifest(sub, entry_point="policy:NoSuchPolicy")
    with pytest.raises(SubmissionError, match="no class 'NoSuchPolicy'"):
        build_policy(read_manifest(sub), "press_switch")


def test_pickled_weights_are_refused(sub):
    with open(sub / "weights.safetensors", "wb") as f:
        pickle.dump({"view_offset": torch.zeros(2)}, f)
    with pytest.raises(SubmissionError, match="not a safetensors file"):
        build_policy(read_manifest(sub), "press_switch")


def test_code_that_unpickles_is_refused(sub):
    (sub / "sneaky.py").write_text(
        "import pickle\nclass Sneaky:\n    def __init__(self, weights, task):\n"
        "        pickle.loads(b'\\x80\\x04K\\x01.')\n")
    edit_manifest(sub, entry_point="sneaky:Sneaky")
    with pytest.raises(SubmissionError, match="unpickle"):
        build_policy(read_manifest(sub), "press_switch")
    assert pickle.loads(pickle.dumps(1)) == 1  # the guard is lifted afterwards


def test_example_submission_evaluates_end_to_end(sub, tmp_path):
    results = tmp_path / "lb" / "results.csv"
    code = bench_main(["--submission", str(sub), "--tasks", "press_switch", "--seeds", "1", "--episodes", "1",
                       "--profile", "smoke", "--results", str(results), "--runs", str(tmp_path / "runs"), "--video"])
    assert code == 0
    rows = read_results(results)
    assert len(rows) == 1 and bool(rows.submission.iloc[0]) and rows.sr.iloc[0] == 1.0
    assert "privileged" in rows.notes.iloc[0]
    assert (tmp_path / "lb" / "LEADERBOARD.md").exists()
    context, records = episodes.read_records(episodes.records_path(results, "smoke", rows.run_id.iloc[0]))
    assert context["submission"] and context["method"] == "scripted_waypoints" and records[0].success
    video, = (tmp_path / "runs" / "videos" / "smoke" / "press_switch" / "scripted_waypoints" / "seed0").glob("*.mp4")
    reader = imageio_ffmpeg.read_frames(str(video))
    next(reader)
    assert video.name == "episode000_seed10000.mp4" and sum(1 for _ in reader) > 1 + 3 * 2  # the motion, too


def test_the_evaluate_entry_point_prints_metrics_and_writes_records(sub, tmp_path, capsys):
    from ota_skill.evaluate import main as evaluate_main
    out = tmp_path / "episodes.jsonl"
    assert evaluate_main(["--submission", str(sub), "--task", "press_switch", "--episodes", "1",
                          "--records", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "scripted_waypoints on press_switch" in printed and "sr" in printed and "visibility" in printed
    context, records = episodes.read_records(out)
    assert context["submission"] and context["run_id"] is None and len(records) == 1 and records[0].success
    with pytest.raises(SystemExit):
        evaluate_main(["--run", str(tmp_path)])  # no config.json: not a run directory
    assert "no config.json" in capsys.readouterr().err


def test_the_command_line_prints_its_usage(capsys):
    with pytest.raises(SystemExit) as info:
        submissions_main(["--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert "usage: python3 -m ota_skill.submissions" in out and "validate" in out and "export" in out
    with pytest.raises(SystemExit) as info:
        submissions_main([])
    assert info.value.code == 2 and "required" in capsys.readouterr().err


@pytest.mark.parametrize("example, said", [(EXAMPLE, "observe -> ["), (EXPORTED, "act -> [")])
def test_validate_accepts_both_examples(capsys, example, said):
    assert submissions_main(["validate", str(example), "--tasks", "press_switch"]) == 0
    out = capsys.readouterr().out
    assert f"ok   manifest: '{example.name}'" in out and f"ok   press_switch: {said}" in out
    assert out.rstrip().endswith(": valid")


@pytest.mark.parametrize("methods, problem", [
    (dict(act="return torch.zeros(1, 7)"), "act(): returned shape (1, 7); expected (1, 8)"),
    (dict(reset="raise ValueError('no reset for you')"), "reset(): raised ValueError: no reset for you"),
])
def test_validate_rejects_a_broken_variant_and_says_why(tmp_path, capsys, methods, problem):
    sub = make_submission(tmp_path / "sub", **methods)
    assert submissions_main(["validate", str(sub)]) == 1
    out = capsys.readouterr().out
    assert f"FAIL press_switch: submission 'stay_put', task 'press_switch', episode 0, step 0, {problem}" in out
    assert out.rstrip().endswith("INVALID (1 problem)")


def test_validate_reports_a_manifest_problem_without_running_code(tmp_path, capsys):
    sub = make_submission(tmp_path / "sub")
    (sub / "weights.safetensors").write_bytes(pickle.dumps({"scale": 1}))
    assert submissions_main(["validate", str(sub)]) == 1
    assert "FAIL weights:" in capsys.readouterr().out


def test_the_manifest_metadata_is_read_in_order_and_the_leaderboard_shows_it(sub, tmp_path):
    import pandas as pd

    from ota_skill.leaderboard.submission_info import submissions_section
    from ota_skill.submissions.manifest import METADATA

    edit_manifest(sub, license="Apache-2.0", paper="https://example.org/paper | v2", demos=30, compute=None)
    read = read_manifest(sub)
    assert read.metadata == (("paper", "https://example.org/paper | v2"), ("demos", 30),
                             ("training_budget", "none: scripted, no learning"), ("license", "Apache-2.0"))
    assert [k for k, _ in read.metadata] == [k for k in METADATA if k in dict(read.metadata)]
    board = tmp_path / "lb"
    shutil.copytree(sub, board / "submissions" / "scripted_waypoints")
    rows = pd.DataFrame({"method": ["scripted_waypoints", "scripted_waypoints.hidden", "ours", "elsewhere"],
                         "submission": [True, True, False, True]})
    lines = submissions_section(rows, board / "results.csv").splitlines()
    assert lines[0] == "## Submissions" and lines[-4].startswith("| Submission | Authors | Paper | Code | Demos |")
    assert lines[-2] == "| elsewhere † | – | – | – | – | – | – | – |"  # no folder beside the results
    assert lines[-1] == ("| scripted_waypoints † | ota-skill maintainers | https://example.org/paper \\| v2 | – | 30 "
                         "| none: scripted, no learning | – | Apache-2.0 |")
    assert submissions_section(rows[~rows.submission], board / "results.csv") is None
