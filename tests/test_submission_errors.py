"""Every bad submission output ends the evaluation with a SubmissionError naming where and what; results.csv stays."""

import pytest

from ota_skill.bench import main as bench_main
from tests.submission_kit import edit_manifest, make_submission, results_with_a_row

WHERE = "submission 'stay_put', task 'press_switch', episode 0, step 0"


def bench(sub, tmp_path, *extra) -> int:
    """`bench --submission` on press_switch, one episode, into tmp_path/lb/results.csv."""
    return bench_main(["--submission", str(sub), "--tasks", "press_switch", "--seeds", "1", "--episodes", "1",
                       "--profile", "smoke", "--results", str(tmp_path / "lb" / "results.csv"),
                       "--runs", str(tmp_path / "runs"), *extra])


@pytest.mark.parametrize("methods, message", [
    (dict(act="return torch.full((1, 8), float('nan'))"), f"{WHERE}, act(): returned a NaN or inf"),
    (dict(act="return torch.zeros(2, 4)"), f"{WHERE}, act(): returned shape (2, 4); expected (1, 8)"),
    (dict(observe="return torch.zeros(2, 1)"), f"{WHERE}, observe(): returned shape (2, 1); expected (1, 2)"),
    (dict(act="return torch.zeros(1, 8, dtype=torch.int64)"), "act(): returned dtype int64; expected a float"),
    (dict(act="return [0.0] * 8"), "act(): returned a list; expected a float tensor"),
    (dict(act="return torch.tensor([[5.0, 0, 0.2, 0, 1, 0, 0, 1]])"), "expected it inside the workspace"),
    (dict(act="return torch.tensor([[0.0, 0, 0.2, 0, 2, 0, 0, 1]])"), "of norm 2.0000; expected a unit quaternion"),
    (dict(act="return torch.tensor([[0.0, 0, 0.2, 0, 1, 0, 0, 3]])"),
     "gripper_open 3.0000; expected a value in [0, 1]"),
    (dict(observe="return torch.tensor([[3.0, 0.0]])"), "observe(): returned viewpoint [[3., 0.]]; expected theta in"),
    (dict(act="return 1 / 0"), f"{WHERE}, act(): raised ZeroDivisionError: division by zero"),
])
def test_a_bad_output_is_named_and_nothing_is_written(tmp_path, capsys, methods, message):
    sub = make_submission(tmp_path / "sub", **methods)
    before = results_with_a_row(tmp_path / "lb" / "results.csv")
    assert bench(sub, tmp_path) == 2
    err = capsys.readouterr().err
    assert message in err and "validation failed, nothing evaluated" in err
    assert (tmp_path / "lb" / "results.csv").read_bytes() == before
    assert not (tmp_path / "lb" / "episodes").exists() and not (tmp_path / "lb" / "LEADERBOARD.md").exists()


def test_a_policy_exception_keeps_its_own_traceback(tmp_path, capsys):
    sub = make_submission(tmp_path / "sub", act="return self.helper()")
    (sub / "policy.py").write_text((sub / "policy.py").read_text() + "\n    def helper(self):\n        raise "
                                   "RuntimeError('the net is not loaded')\n")
    before = results_with_a_row(tmp_path / "lb" / "results.csv")
    assert bench(sub, tmp_path) == 2
    err = capsys.readouterr().err
    assert f"{WHERE}, act(): raised RuntimeError: the net is not loaded" in err
    assert "the policy's own traceback" in err and "policy.py" in err and "in helper" in err
    assert (tmp_path / "lb" / "results.csv").read_bytes() == before


@pytest.mark.parametrize("tasks_arg, message", [
    ("press_swich", "unknown task(s) ['press_swich']: use one of ['basketball_in_hoop',"),
    ("open_drawer", "does not declare ['open_drawer']; it declares ['press_switch']"),
])
def test_a_mistyped_or_undeclared_task_lists_the_valid_ones(tmp_path, capsys, tasks_arg, message):
    sub = make_submission(tmp_path / "sub")
    before = results_with_a_row(tmp_path / "lb" / "results.csv")
    code = bench_main(["--submission", str(sub), "--tasks", tasks_arg, "--profile", "smoke",
                       "--results", str(tmp_path / "lb" / "results.csv"), "--runs", str(tmp_path / "runs")])
    assert code == 2 and message in capsys.readouterr().err
    assert (tmp_path / "lb" / "results.csv").read_bytes() == before


@pytest.mark.parametrize("name", ["ours", "Oracle", "ours_no_aug", "C2F (front)", "mine.hidden"])
def test_the_project_s_own_names_are_refused(tmp_path, capsys, name):
    sub = make_submission(tmp_path / "sub")
    edit_manifest(sub, name=name)
    before = results_with_a_row(tmp_path / "lb" / "results.csv")
    assert bench(sub, tmp_path) == 2
    err = capsys.readouterr().err
    assert "taken by the project's own methods" in err or "letters, digits" in err
    assert (tmp_path / "lb" / "results.csv").read_bytes() == before
