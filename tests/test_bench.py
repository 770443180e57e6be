"""The benchmark end to end on the smoke profile (issue 5's CI check), its plan, its reuse of finished runs and
its redoing of runs whose code changed."""

import importlib
import json
import os
import shutil
from pathlib import Path

import pytest

from ota_skill import versions
from ota_skill.bench import main as bench_main
from ota_skill.benchmark import grid
from ota_skill.benchmark.grid import Run, is_finished, set_aside_if_stale
from ota_skill.evaluation import episodes
from ota_skill.leaderboard import read_results, read_viewpoints
from ota_skill.training import config as training_config

METHODS = "ours,c2f_front,random_active"


@pytest.fixture(scope="module")
def smoke_bench(tmp_path_factory):
    root = tmp_path_factory.mktemp("bench")
    args = ["--tasks", "press_switch", "--methods", METHODS, "--profile", "smoke", "--seeds", "1",
            "--episodes", "1", "--results", str(root / "lb" / "results.csv"), "--runs", str(root / "runs")]
    assert bench_main(args) == 0
    return root, args


def test_smoke_bench_writes_rows_and_tables(smoke_bench):
    root, _ = smoke_bench
    rows = read_results(root / "lb" / "results.csv")
    assert sorted(rows.method) == sorted(METHODS.split(","))
    assert set(rows.profile) == {"smoke"} and set(rows.episodes) == {1} and not rows.submission.any()
    assert (rows.updates > 0).all()
    views = read_viewpoints(root / "lb" / "viewpoints.csv")
    assert set(views.method) <= {"ours", "random_active"} and len(views) >= 2
    md = (root / "lb" / "LEADERBOARD.md").read_text()
    assert "smoke" in md and "Ours" in md and "C2F (front)" in md
    for row in rows.itertuples():  # every row's episodes are recorded beside it, and agree with it
        path = episodes.records_path(root / "lb" / "results.csv", "smoke", row.run_id)
        context, records = episodes.read_records(path)
        assert context["method"] == row.method and len(records) == 1 and records[0].env_seed == 10_000
        assert (len(records[0].viewpoints) > 0) == (row.method != "c2f_front")
    assert "### What looking costs" in md and "No row of this profile" not in md
    assert rows.train_scenes_sr.isna().all()  # smoke runs no episodes on the training scenes


def test_rerun_reuses_finished_runs(smoke_bench, capsys):
    root, args = smoke_bench
    before = read_results(root / "lb" / "results.csv")
    assert bench_main(args) == 0
    assert "(3 already finished, 0 resume from their checkpoints)" in capsys.readouterr().out
    assert read_results(root / "lb" / "results.csv").equals(before)


def test_unknown_method_is_an_argument_error(capsys):
    with pytest.raises(SystemExit):
        bench_main(["--methods", "dqn_plus", "--tasks", "press_switch"])
    assert "unknown method" in capsys.readouterr().err


def test_ray_executor_on_a_local_instance_writes_to_the_same_csv(smoke_bench, tmp_path):
    # Ray is the [ray] extra: skipped without it, except where CI installs it and says so (OTA_REQUIRE_RAY=1)
    ray = importlib.import_module("ray") if os.environ.get("OTA_REQUIRE_RAY") else pytest.importorskip("ray")
    root, _ = smoke_bench
    results = root / "lb" / "results.csv"
    args = ["--tasks", "press_switch", "--methods", "c2f_front", "--profile", "smoke", "--seeds", "1",
            "--episodes", "1", "--results", str(results), "--runs", str(tmp_path / "runs"), "--executor", "ray"]
    before = read_results(results).set_index("method")
    try:
        assert bench_main(args) == 0
    finally:
        ray.shutdown()
    after = read_results(results).set_index("method")
    assert sorted(after.index) == sorted(before.index)  # its own row replaced, the others untouched
    assert after.drop("c2f_front").equals(before.drop("c2f_front"))
    row = after.loc["c2f_front"]
    assert row.profile == "smoke" and row.episodes == 1 and 1 <= row.el <= 10 and row.run_id != ""


def test_a_run_trained_under_another_task_version_is_set_aside_not_reused(smoke_bench, tmp_path):
    root, _ = smoke_bench
    run = Run("c2f_front", "press_switch", 0, "smoke", 1)
    fresh = tmp_path / "fresh"
    shutil.copytree(run.run_dir(root / "runs"), fresh)
    set_aside_if_stale(run, fresh)
    assert is_finished(fresh)
    old = tmp_path / "old"
    shutil.copytree(fresh, old)
    config = json.loads((old / "config.json").read_text())
    config["demo_version"] = "0" * 12  # as if the task's code changed after training
    (old / "config.json").write_text(json.dumps(config))
    set_aside_if_stale(run, old)
    assert not is_finished(old)
    assert not old.exists() and (tmp_path / "old.stale" / "checkpoint.safetensors").exists()


@pytest.fixture
def c2f_copy(smoke_bench, tmp_path, monkeypatch):
    """A copy of the smoke bench's c2f_front run and results, and bench arguments for it; no per-process config
    cache."""
    root, _ = smoke_bench
    run = Run("c2f_front", "press_switch", 0, "smoke", 1)
    shutil.copytree(run.run_dir(root / "runs"), run.run_dir(tmp_path / "runs"))
    (tmp_path / "lb").mkdir()
    shutil.copy(root / "lb" / "results.csv", tmp_path / "lb" / "results.csv")
    monkeypatch.setattr(grid, "_run_config", grid._run_config.__wrapped__)
    args = ["--tasks", "press_switch", "--methods", "c2f_front", "--profile", "smoke", "--seeds", "1",
            "--episodes", "1", "--results", str(tmp_path / "lb" / "results.csv"), "--runs", str(tmp_path / "runs")]
    return run, run.run_dir(tmp_path / "runs"), args


def c2f_row(args):
    """The c2f_front row of the results file in `args`."""
    rows = read_results(args[args.index("--results") + 1])
    return rows[rows.method == "c2f_front"].iloc[0]


def test_a_training_code_change_is_reported_and_retrains_the_run(c2f_copy, monkeypatch, capsys):
    run, run_dir, args = c2f_copy
    old_row = c2f_row(args)
    assert old_row.code_version == run.code_version()
    monkeypatch.setattr(training_config, "training_version", lambda config: "feedc0de0000")  # as if agents/ changed
    assert bench_main(args) == 0
    out = capsys.readouterr().out
    old_training = old_row.code_version.split(".")[0]
    assert f"c2f_front/press_switch/seed0/smoke: code_version {old_row.code_version} -> feedc0de0000." in out
    assert f"trained under another code_version ({old_training} -> feedc0de0000); moved to seed0.stale" in out
    assert json.loads((run_dir / "config.json").read_text())["code_version"] == "feedc0de0000"
    assert (run_dir.with_name("seed0.stale") / "checkpoint.safetensors").exists()
    new_row = c2f_row(args)
    assert new_row.code_version.startswith("feedc0de0000.") and new_row.run_id == run.run_id() != old_row.run_id


def test_an_evaluation_code_change_re_evaluates_without_retraining(c2f_copy, monkeypatch, capsys):
    run, run_dir, args = c2f_copy
    checkpoint = (run_dir / "checkpoint.safetensors").read_bytes()
    old_id = c2f_row(args).run_id
    monkeypatch.setattr(versions, "evaluation_version", lambda root=None: "0" * 12)
    assert bench_main(args) == 0
    out = capsys.readouterr().out
    assert "code_version" in out and "redo" in out and "retraining" not in out
    assert (run_dir / "checkpoint.safetensors").read_bytes() == checkpoint
    assert c2f_row(args).code_version.endswith("." + "0" * 12)
    results = args[args.index("--results") + 1]
    assert episodes.records_path(results, "smoke", c2f_row(args).run_id).exists()
    assert not episodes.records_path(results, "smoke", old_id).exists()  # the replaced row's records are gone


def test_the_cli_hands_ray_runs_of_an_importable_module():
    """`python -m ota_skill.bench` runs as `__main__`; what Ray pickles for its workers (`execute`, `Run`) is defined
    in `ota_skill.benchmark.grid`, which they can import."""
    import pickle
    import runpy

    cli = runpy.run_module("ota_skill.bench", run_name="ota_skill_bench_cli")  # the command's code, main not called
    assert "execute" not in cli and "Run" not in cli  # the command line defines nothing Ray runs
    assert "from ota_skill.benchmark.grid import" in Path(cli["__file__"]).read_text()
    assert grid.execute.__module__ == grid.Run.__module__ == "ota_skill.benchmark.grid"
    run = Run("ours", "press_switch", 0, "smoke", 1)
    assert pickle.loads(pickle.dumps((grid.execute, run))) == (grid.execute, run)


def test_the_plan_counts_the_demos_to_record_and_each_run_at_its_profiles_measured_time(tmp_path):
    from ota_skill.benchmark.grid import DEMO_SECONDS, Run, estimate_seconds, missing_demos
    from ota_skill.training.profiles import PROFILES

    runs = [Run(m, "press_switch", 0, "smoke", 2) for m in ("c2f_front", "ours")]
    assert missing_demos(runs, tmp_path / "demos") == {"press_switch": 2}  # smoke trains on 2 demos
    est = estimate_seconds(runs, tmp_path / "runs", 2, {"press_switch": 2})
    assert est == pytest.approx((2 * PROFILES["smoke"].seconds_per_run + 2 * DEMO_SECONDS) / 2)


def test_a_profile_with_eval_at_keeps_those_checkpoints_and_writes_a_row_at_each(c2f_copy, monkeypatch, capsys):
    from dataclasses import replace

    from ota_skill.agents.checkpoint import kept_checkpoint, read_checkpoint
    from ota_skill.training import profiles

    run, run_dir, args = c2f_copy
    monkeypatch.setitem(profiles.PROFILES, "smoke", replace(profiles.PROFILES["smoke"], eval_at=(3,), fit_heldout=1,
                                                            train_scenes=1))
    assert bench_main(args) == 0  # the copied run kept no checkpoint at 3 updates: set aside and retrained
    assert "no checkpoint kept at [3]" in capsys.readouterr().out
    assert read_checkpoint(run_dir, kept_checkpoint(3))[1]["updates"] == 3
    rows = read_results(args[args.index("--results") + 1])
    mine = rows[rows.method == "c2f_front"].sort_values("updates")
    assert mine.updates.tolist() == [3, 6] and mine.run_id.nunique() == 2
    assert mine.run_id.iloc[-1] == run.run_id() and mine.run_id.iloc[0] == run.run_id(3)
    for run_id in mine.run_id:  # the evaluation's episodes only: not those on the training scenes
        _, records = episodes.read_records(episodes.records_path(Path(args[args.index("--results") + 1]), "smoke",
                                                                 run_id))
        assert [r.env_seed for r in records] == [10_000]
    from ota_skill.training.fit import logged_fit  # each row carries the fit its run scored at its updates
    assert [logged_fit(run_dir, u)["fit_train"] for u in (3, 6)] == pytest.approx(mine.fit_train.tolist())
    assert [logged_fit(run_dir, u)["fit_rotation_deg"] for u in (3, 6)] == pytest.approx(mine.fit_rotation_deg.tolist())
    assert mine.fit_heldout.between(0, 1).all() and mine.fit_gripper.between(0, 1).all()
    assert mine.fit_rotation_deg.between(0, 180).all()
    assert mine.train_scenes_sr.isin([0.0, 1.0]).all()  # one episode on training scene 0 at each checkpoint
    assert rows[rows.method != "c2f_front"].train_scenes_sr.isna().all()  # the smoke bench's rows, without them


def test_a_profile_asking_for_more_training_scenes_than_demos_is_refused_at_the_plan(tmp_path, monkeypatch, capsys):
    from dataclasses import replace

    from ota_skill.training import profiles
    monkeypatch.setitem(profiles.PROFILES, "smoke", replace(profiles.PROFILES["smoke"], train_scenes=3))
    with pytest.raises(SystemExit):
        bench_main(["--tasks", "press_switch", "--methods", "c2f_front", "--profile", "smoke", "--seeds", "1",
                    "--episodes", "1", "--results", str(tmp_path / "results.csv"), "--runs", str(tmp_path / "runs")])
    assert "train_scenes 3 exceeds the 2 demos c2f_front trains on" in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()
    monkeypatch.setitem(profiles.PROFILES, "smoke", replace(profiles.PROFILES["smoke"], train_scenes=2))
    assert grid.train_scenes(Run("c2f_front", "press_switch", 0, "smoke", 1)) == 2  # as many as its demos
