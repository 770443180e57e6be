"""Leaderboard: schema validation, atomic upserts, rendered tables and figures."""
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from ota_skill import leaderboard as lb
from ota_skill.evaluation import episodes
from ota_skill.evaluation.metrics import LOOKING, METRICS, EpisodeRecord, summarise
from ota_skill.leaderboard.schema import FIT, ON_TRAINING
from ota_skill.names import KNOWN_METHODS, TASKS

CODE_VERSION = "0123456789ab.ba9876543210"
"""A well-formed `code_version` (training.evaluation)."""
REPO = Path(__file__).resolve().parents[1]


def row(method="ours", task="press_switch", seed=0, sr=0.5, **changes) -> dict:
    """A valid results row of 10 episodes without the looking columns (as rows before schema 3); `changes`
    overrides any column."""
    summary = {**dict.fromkeys(METRICS, 0.1), **dict.fromkeys(LOOKING, math.nan), "sr": sr, "el": 5.0, "fi": 2.0,
               "ni": 3.0, "ef": 0.2, "to": 0.3}
    r = lb.result_row(summary, method=method, task=task, seed=seed, profile="quick", episodes=10, updates=100,
                      demos=30, device="cpu", run_id=f"{method}__{task}__{seed}", code_version=CODE_VERSION)
    return {**r, **changes}


def episode(success: bool, length: int, viewpoints=((0.6, 0.0),), visibility=1.0) -> EpisodeRecord:
    """A recorded episode: a success in `length` steps or a timeout, the camera at `viewpoints` (cycled) from a
    reset view at the last of them."""
    end = "success" if success else "timeout"
    length = length if success else 10
    return EpisodeRecord(success=success, length=length, end=end, statuses=["reached"] * length,
                         interacted=[True] * length,
                         viewpoints=[viewpoints[t % len(viewpoints)] for t in range(length)],
                         initial_viewpoint=viewpoints[-1], visibility=[visibility] * length)


def recorded_row(results: Path, records: list[EpisodeRecord], method="ours", task="press_switch", seed=0,
                 **changes) -> dict:
    """The results row of `records` (written to its records file beside `results`)."""
    r = {**lb.result_row(summarise(records), method=method, task=task, seed=seed, profile="quick",
                         episodes=len(records), updates=100, demos=30, device="cpu",
                         run_id=f"{method}{task}{seed}"[:12], code_version=CODE_VERSION), **changes}
    episodes.write_records(episodes.records_path(results, "quick", r["run_id"]), records, method=method, task=task,
                           seed=seed, submission=r["submission"], camera_set="active", profile="quick",
                           run_id=r["run_id"])
    return r


def temp_files(folder: Path) -> list[Path]:
    """Temp files left in a folder."""
    return list(folder.glob(".*.tmp"))


def lines(path: Path) -> list[str]:
    """A file's lines."""
    return path.read_text().splitlines()


# ---- schema ------------------------------------------------------------------------------------

def test_result_row_matches_schema_and_round_trips(tmp_path):
    r = row(notes="a, \"quoted\"\nnote", assig=math.nan)
    assert list(r) == [c.name for c in lb.RESULTS_SCHEMA]
    assert r["package_version"] and r["git_commit"] and r["date"]
    path = tmp_path / "results.csv"
    lb.upsert_rows(path, [r])
    back = lb.read_results(path)
    assert back.loc[0, "notes"] == r["notes"] and math.isnan(back.loc[0, "assig"])
    assert back.loc[0, "sr"] == 0.5 and back.loc[0, "seed"] == 0 and not back.loc[0, "submission"]


def test_git_commit_is_dirty_only_for_changes_to_the_package(tmp_path):
    from ota_skill.leaderboard.csv_rows import git_commit
    repo, package = tmp_path / "repo", tmp_path / "repo" / "ota_skill"
    (repo / "leaderboard").mkdir(parents=True)
    package.mkdir()
    (package / "code.py").write_text("x = 1\n")
    (repo / "leaderboard" / "results.csv").write_text("a\n")
    def git(*cmd):
        return subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *cmd], cwd=repo, check=True,
                              capture_output=True)

    git("init", "-q")
    git("add", ".")
    git("commit", "-qm", "init")
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=repo, capture_output=True, text=True).stdout.strip()
    assert git_commit(package) == head
    (repo / "leaderboard" / "results.csv").write_text("a\nb\n")  # a bench writing its results as it runs
    assert git_commit(package) == head
    (package / "code.py").write_text("x = 2\n")
    assert git_commit(package) == head + "+dirty"
    assert git_commit(tmp_path) == "unknown"  # not the top of a checkout's package


@pytest.mark.parametrize("edit, message", [
    (lambda df: df.drop(columns="device"), r"missing column\(s\) \['device'\]"),
    (lambda df: df.assign(extra="x"), r"unknown column\(s\) \['extra'\]"),
    (lambda df: df.assign(sr="abc"), "column 'sr': bad value 'abc'"),
    (lambda df: df.assign(sr="1.5"), "column 'sr': bad value '1.5'"),
    (lambda df: df.assign(seed="1.5"), "column 'seed'"),
    (lambda df: df.assign(submission="yes"), "column 'submission'"),
    (lambda df: df.assign(profile="huge"), "column 'profile': bad value 'huge'"),
    (lambda df: df.assign(task="stack_cups"), "column 'task'"),
    (lambda df: df.assign(date="yesterday"), "column 'date'"),
    (lambda df: df.assign(device=""), "column 'device'"),
    (lambda df: df.assign(method="my_policy"), "not a known method"),
    (lambda df: df.assign(code_version="0123456789ab"[:-1]), "column 'code_version'"),
    (lambda df: df.assign(code_version=CODE_VERSION + ".0"), "column 'code_version'"),
    (lambda df: pd.concat([df, df]), "duplicate key"),
])
def test_schema_violations_raise(tmp_path, edit, message):
    path = tmp_path / "results.csv"
    lb.upsert_rows(path, [row()])
    edit(pd.read_csv(path, dtype=str, keep_default_na=False)).to_csv(path, index=False)
    with pytest.raises(lb.LeaderboardError, match=message):
        lb.read_results(path)


def test_submission_may_use_its_own_name_and_is_a_separate_key(tmp_path):
    path = tmp_path / "results.csv"
    lb.upsert_rows(path, [row(), row(submission=True), row(method="my_policy", submission=True)])
    assert len(lb.read_results(path)) == 3


def test_bad_new_rows_are_refused_before_touching_the_file(tmp_path):
    path = tmp_path / "results.csv"
    lb.upsert_rows(path, [row()])
    before = path.read_bytes()
    with pytest.raises(lb.LeaderboardError, match="profile"):
        lb.upsert_rows(path, [row(seed=1, profile="nightly")])
    with pytest.raises(lb.LeaderboardError, match="missing or unknown columns"):
        lb.upsert_rows(path, [{k: v for k, v in row(seed=1).items() if k != "notes"}])
    with pytest.raises(lb.LeaderboardError, match="duplicate key"):
        lb.upsert_rows(path, [row(seed=1), row(seed=1)])
    assert path.read_bytes() == before


def test_a_schema_1_file_is_read_and_its_rows_kept_verbatim_when_upgraded(tmp_path):
    path = tmp_path / "results.csv"  # the layout written before code_version existed
    lb.upsert_rows(path, [row(), row(seed=1)])
    written = pd.read_csv(path, dtype=str, keep_default_na=False)
    written[list(lb.RESULTS_LAYOUTS[1])].to_csv(path, index=False)
    assert lines(path)[0].split(",") == list(lb.RESULTS_LAYOUTS[1])
    old = lb.read_results(path)
    assert len(old) == 2 and (old.code_version == "").all()
    lb.upsert_rows(path, [row(method="ours", task="press_switch", seed=7, submission=True)])
    new = lb.read_results(path)
    assert lines(path)[0].split(",") == list(lb.RESULTS_LAYOUTS[lb.RESULTS_SCHEMA_VERSION])
    kept = new[new.run_id.isin(old.run_id)].reset_index(drop=True)
    pd.testing.assert_frame_equal(kept, old.sort_values(list(lb.RESULTS_KEY)).reset_index(drop=True))
    assert new.code_version[~new.run_id.isin(old.run_id)].tolist() == [CODE_VERSION]


def test_a_schema_2_file_is_read_with_the_looking_columns_empty_and_upgraded(tmp_path):
    path = tmp_path / "results.csv"
    lb.upsert_rows(path, [row(), row(seed=1)])
    old = pd.read_csv(path, dtype=str, keep_default_na=False).drop(columns=list(LOOKING + FIT + ON_TRAINING))
    assert tuple(old.columns) == lb.RESULTS_LAYOUTS[2]
    old.to_csv(path, index=False)
    kept = [ln for ln in lines(path)[1:] if "__1," in ln]
    assert lb.read_results(path).views.isna().all()
    lb.upsert_rows(path, [row(seed=0, views=4.0)])
    assert lines(path)[0].split(",") == list(lb.RESULTS_LAYOUTS[lb.RESULTS_SCHEMA_VERSION])
    new = lb.read_results(path)
    assert new.views.tolist()[0] == 4.0 and math.isnan(new.views.tolist()[1])
    assert len(kept) == 1 and lb.read_results(path).seed.tolist() == [0, 1]


def test_a_schema_3_file_is_read_with_the_fit_columns_empty_and_upgraded(tmp_path):
    path = tmp_path / "results.csv"
    lb.upsert_rows(path, [row(), row(seed=1)])
    old = pd.read_csv(path, dtype=str, keep_default_na=False).drop(columns=list(FIT + ON_TRAINING))
    assert tuple(old.columns) == lb.RESULTS_LAYOUTS[3]
    old.to_csv(path, index=False)
    assert lb.read_results(path).fit_train.isna().all()
    lb.upsert_rows(path, [row(seed=0, fit_train=0.9, fit_heldout=0.8)])
    assert lines(path)[0].split(",") == list(lb.RESULTS_LAYOUTS[lb.RESULTS_SCHEMA_VERSION])
    new = lb.read_results(path)
    assert new.fit_train.tolist()[0] == 0.9 and math.isnan(new.fit_heldout.tolist()[1])
    with pytest.raises(lb.LeaderboardError):
        lb.upsert_rows(path, [row(seed=2, fit_train=1.5)])


def test_a_schema_4_file_is_read_with_the_on_training_columns_empty_and_upgraded(tmp_path):
    path = tmp_path / "results.csv"
    lb.upsert_rows(path, [row(fit_train=0.9, fit_heldout=0.8), row(seed=1)])
    old = pd.read_csv(path, dtype=str, keep_default_na=False).drop(columns=list(ON_TRAINING))
    assert tuple(old.columns) == lb.RESULTS_LAYOUTS[4] and lb.RESULTS_SCHEMA_VERSION == 5
    assert lb.RESULTS_LAYOUTS[5] == tuple(c.name for c in lb.RESULTS_SCHEMA)
    old.to_csv(path, index=False)
    read = lb.read_results(path)
    assert read[list(ON_TRAINING)].isna().all().all() and read.fit_train.tolist()[0] == 0.9
    lb.upsert_rows(path, [row(seed=2, fit_rotation_deg=3.1, fit_gripper=0.99, train_scenes_sr=0.85)])
    assert lines(path)[0].split(",") == list(lb.RESULTS_LAYOUTS[5])
    new = lb.read_results(path).set_index("seed")
    assert new.loc[2, list(ON_TRAINING)].tolist() == [3.1, 0.99, 0.85]
    assert new.loc[[0, 1], list(ON_TRAINING)].isna().all().all() and new.loc[0, "fit_heldout"] == 0.8
    before = path.read_bytes()
    for bad in (dict(fit_rotation_deg=-1.0), dict(fit_rotation_deg=181.0), dict(fit_gripper=1.5),
                dict(train_scenes_sr=-0.1), dict(train_scenes_sr=2.0)):
        with pytest.raises(lb.LeaderboardError, match=next(iter(bad))):
            lb.upsert_rows(path, [row(seed=3, **bad)])
    assert path.read_bytes() == before


def test_result_row_takes_the_logged_fit_and_the_training_scenes_sr():
    summary = {**dict.fromkeys(METRICS, 0.1), **dict.fromkeys(LOOKING, math.nan)}
    args = dict(method="ours", task="press_switch", seed=0, profile="quick", episodes=1, updates=0, demos=0,
                device="cpu", run_id="x", code_version=CODE_VERSION)
    r = lb.result_row(summary, **args, fit={"fit_train": 0.9, "fit_rotation_deg": 4.0, "fit_gripper": 0.5},
                      train_scenes_sr=0.25)
    assert (r["fit_train"], r["fit_rotation_deg"], r["fit_gripper"], r["train_scenes_sr"]) == (0.9, 4.0, 0.5, 0.25)
    assert math.isnan(r["fit_heldout"])
    bare = lb.result_row(summary, **args)
    assert all(math.isnan(bare[c]) for c in FIT + ON_TRAINING)


def test_result_row_needs_every_metric():
    with pytest.raises(lb.LeaderboardError, match="lacks"):
        lb.result_row(dict.fromkeys(METRICS, 0.1), method="ours", task="press_switch", seed=0, profile="quick",
                      episodes=1, updates=0, demos=0, device="cpu", run_id="x", code_version=CODE_VERSION)


def test_a_file_of_an_unknown_layout_names_its_columns(tmp_path):
    path = tmp_path / "results.csv"
    lb.upsert_rows(path, [row()])
    df = pd.read_csv(path, dtype=str, keep_default_na=False)
    df.drop(columns=["code_version", "notes"]).to_csv(path, index=False)
    with pytest.raises(lb.LeaderboardError, match=r"missing column\(s\) \['code_version', 'notes'\]"):
        lb.read_results(path)


# ---- upsert --------------------------------------------------------------------------------------

def test_rerun_replaces_its_own_row_only(tmp_path):
    path = tmp_path / "results.csv"
    lb.upsert_rows(path, [row(seed=0), row(seed=1), row(method="c2f_front")])
    others = [ln for ln in lines(path) if "ours__press_switch__0" not in ln]
    lb.upsert_rows(path, [row(seed=0, sr=0.9, notes="rerun")])
    df = lb.read_results(path)
    assert len(df) == 3
    mine = df[(df.method == "ours") & (df.seed == 0)]
    assert mine.sr.tolist() == [0.9] and mine.notes.tolist() == ["rerun"]
    assert [ln for ln in lines(path) if "ours__press_switch__0" not in ln] == others  # verbatim


def test_malformed_existing_csv_is_reported_not_overwritten(tmp_path):
    path = tmp_path / "results.csv"
    for garbage in ("", "method,task\nours\n", 'a,b\n1,2,3,4\n"unterminated\n', "not,a,leaderboard\n1,2,3\n"):
        path.write_text(garbage)
        with pytest.raises(lb.LeaderboardError):
            lb.upsert_rows(path, [row()])
        assert path.read_text() == garbage
    assert temp_files(tmp_path) == []


def test_truncated_row_is_reported(tmp_path):
    path = tmp_path / "results.csv"
    lb.upsert_rows(path, [row(), row(seed=1)])
    text = path.read_text()
    path.write_text(text[: text.rindex(",ours__")])  # the last row loses its trailing fields
    n = len(lb.RESULTS_SCHEMA)  # run_id, code_version and notes lost
    with pytest.raises(lb.LeaderboardError, match=f"row 2 has {n - 3} fields, the header {n}"):
        lb.read_results(path)


def test_failed_replace_keeps_old_file_and_leaves_no_temp(tmp_path, monkeypatch):
    path = tmp_path / "results.csv"
    lb.upsert_rows(path, [row()])
    before = path.read_bytes()

    def killed(*args):
        raise KeyboardInterrupt("killed during write")
    monkeypatch.setattr(os, "replace", killed)
    with pytest.raises(KeyboardInterrupt):
        lb.upsert_rows(path, [row(seed=1)])
    assert path.read_bytes() == before and temp_files(tmp_path) == []


def test_writer_dying_half_way_keeps_old_file_and_leaves_no_temp(tmp_path, monkeypatch):
    path = tmp_path / "results.csv"
    lb.upsert_rows(path, [row()])
    before = path.read_bytes()

    def half_written(self, f, **kwargs):
        f.write(b"method,task\nours,")
        raise OSError("disk full")
    monkeypatch.setattr(pd.DataFrame, "to_csv", half_written)
    with pytest.raises(OSError, match="disk full"):
        lb.upsert_rows(path, [row(seed=1)])
    assert path.read_bytes() == before and temp_files(tmp_path) == []


def test_sigkill_before_rename_keeps_old_file_and_next_write_cleans_up(tmp_path):
    path = tmp_path / "results.csv"
    lb.upsert_rows(path, [row()])
    before = path.read_bytes()
    script = (
        "import os, signal, sys\n"
        "from ota_skill import leaderboard as lb\n"
        "sys.path.insert(0, sys.argv[2])\n"
        "from test_leaderboard import row\n"
        "os.fsync = lambda fd: os.kill(os.getpid(), signal.SIGKILL)\n"
        "lb.upsert_rows(sys.argv[1], [row(seed=1)])\n")
    proc = subprocess.run([sys.executable, "-c", script, str(path), str(Path(__file__).parent)])
    assert proc.returncode == -9
    assert path.read_bytes() == before
    assert len(temp_files(tmp_path)) == 1  # a killed writer cannot clean up ...
    lb.upsert_rows(path, [row(seed=2)])
    assert temp_files(tmp_path) == []  # ... the next writer, holding the lock, does
    assert lb.read_results(path).seed.tolist() == [0, 2]


def test_viewpoints_rerun_replaces_all_rows_of_its_run(tmp_path):
    path = tmp_path / "viewpoints.csv"
    ep = EpisodeRecord(success=True, length=2, end="success", statuses=["reached"] * 2, interacted=[True, True],
                       viewpoints=[(0.5, -1.0), (0.6, 1.0)])
    fixed = EpisodeRecord(success=True, length=1, end="success", statuses=["reached"], interacted=[True])
    assert lb.viewpoint_rows([fixed], method="c2f_front", task="press_switch", seed=0, profile="quick") == []
    lb.upsert_viewpoints(path, lb.viewpoint_rows([ep, ep], method="ours", task="press_switch", seed=0, profile="quick")
                         + lb.viewpoint_rows([ep], method="bc_active", task="press_switch", seed=0, profile="quick"))
    other = lb.read_viewpoints(path).query("method == 'bc_active'").reset_index(drop=True)
    lb.upsert_viewpoints(path, lb.viewpoint_rows([ep], method="ours", task="press_switch", seed=0, profile="quick"))
    df = lb.read_viewpoints(path)
    assert len(df[df.method == "ours"]) == 2  # 4 old rows replaced by 2
    pd.testing.assert_frame_equal(df[df.method == "bc_active"].reset_index(drop=True), other)
    with pytest.raises(lb.LeaderboardError, match="column 'theta'"):
        lb.upsert_viewpoints(path, [{**lb.viewpoint_rows([ep], method="ours", task="press_switch", seed=1,
                                                           profile="quick")[0], "theta": 2.0}])


# ---- paper numbers ---------------------------------------------------------------------------------

@pytest.mark.parametrize("table", ["sr", "el"])
def test_paper_averages_match_their_task_cells(table):
    for method, cells in lb.PAPER[table].items():
        assert set(cells) == set(TASKS) | {"avg"}
        mean = sum(cells[t][0] for t in TASKS) / len(TASKS)
        assert abs(mean - cells["avg"][0]) <= 0.0065, method  # C2F (f+w) SR: the paper prints .72 for .726


def test_paper_tables_agree_with_each_other():
    ours = lb.PAPER["ablation"]["ours"]
    assert ours == lb.PAPER["demos"]["ours"]
    assert (ours["sr"], ours["el"]) == (lb.PAPER["sr"]["ours"]["avg"][0], lb.PAPER["el"]["ours"]["avg"][0])
    info = lb.PAPER["info"]["ours"]
    assert (ours["fi"], ours["ni"], ours["assig"], ours["aiig"]) == (info["fi"][0], info["ni"][0],
                                                                       info["assig"][0], info["aiig"][0])
    for table in ("ablation", "demos"):
        for r in lb.PAPER[table].values():
            assert abs(r["sr"] + r["ef"] + r["to"] - 1) <= 0.011


def test_paper_data_file_names_a_table_for_every_number_and_each_lies_in_its_range():
    df = lb.read_paper_results()
    assert len(df) > 0 and set(df.table) == set(lb.TABLES)  # an empty cell would read as NaN
    assert set(df.method) <= set(KNOWN_METHODS) and set(df.task) <= set(TASKS) | {"avg"}
    assert set(df.statistic) <= {"mean", "std", "max"}
    columns = {c.name: c for c in lb.RESULTS_SCHEMA}
    for r in df.itertuples():
        col = columns[r.metric]
        low, high = (0.0, 1.0) if col.low is None else (col.low, col.high)  # ASSIG, AIIG: fractions
        bounds = (0.0, high - low) if r.statistic == "std" else (low, high)
        assert isinstance(r.value, float) and bounds[0] <= r.value <= bounds[1], r


# ---- render ---------------------------------------------------------------------------------------

@pytest.fixture
def board(tmp_path, one_seed_quick):
    """A tiny results.csv + viewpoints.csv: ours (2 seeds, 2 tasks), C2F front, a submission; no records."""
    results = tmp_path / "leaderboard" / "results.csv"
    lb.upsert_rows(results, [
        row(seed=0, sr=0.7), row(seed=1, sr=0.9),
        row(task="open_drawer", seed=0, sr=0.4), row(task="open_drawer", seed=1, sr=0.6),
        row(method="c2f_front", sr=0.5, assig=0.0, assig_max=0.0, aiig=math.nan, aiig_max=math.nan),
        row(method="my_policy", sr=0.2, submission=True),
    ])
    ep = EpisodeRecord(success=True, length=1, end="success", statuses=["reached"], interacted=[True],
                       viewpoints=[(0.5, 0.25)])
    lb.upsert_viewpoints(results.parent / "viewpoints.csv",
                         lb.viewpoint_rows([ep], method="ours", task="press_switch", seed=0, profile="quick"))
    return results


def section(md: str, title: str) -> str:
    """The text under the `###` heading that starts with `title`, to the next `###` heading (`####` stays in)."""
    return re.split(r"\n### ", md.split(f"### {title}", 1)[1], maxsplit=1)[0]


def table_rows(md: str, title: str, block: str | None = None) -> list[list[str]]:
    """The cells of the first markdown table under a heading that starts with `title` (and, with `block`, under
    its `####` block heading that starts with it)."""
    text = section(md, title)
    if block is not None:
        text = text.split(f"#### {block}", 1)[1].split("\n#### ", 1)[0]
    table = text[text.index("\n|"):].split("\n\n", 1)[0]
    return [[c.strip() for c in ln.strip("|").split(" | ")] for ln in table.splitlines()
            if ln.startswith("|") and not ln.startswith("| ---")]


def labelled(table: list[list[str]], method: int = 0) -> dict[tuple[str, str], list[str]]:
    """Rows by (method, source), the method in column `method`; a paper row has the method of the row above it."""
    source = table[0].index("Source")
    return {(r[method] or prev[method], r[source]): r for prev, r in zip([table[0]] + table, table)}


def interval(cell: str) -> tuple[float, float]:
    """The [low, high] of a cell."""
    low, high = cell.split("[", 1)[1].split("]", 1)[0].split(", ")
    return float(low), float(high)


RANKED, PARTIAL, PRIVILEGED = "Learned methods, ranked", "Partial", "Privileged"
"""The block headings, as `table_rows` matches them."""


def test_render_tables(board):
    md = lb.render(board, board.parent).read_text()
    assert "## Profile `quick`" in md
    ranked_budget = "profile `quick` · 100 updates · 30 demos · 2 training seeds per task · 10 episodes per seed · " \
                    "device cpu"
    assert section(md, "Table I").split("#### ")[1].splitlines()[2] == ranked_budget
    t1 = table_rows(md, "Table I", RANKED)
    assert t1[0] == ["Rank", "Method", "Observes", "Budget", "Source", "Open Drawer", "Press Switch", "On Average",
                     "IQM"]
    by_label = labelled(t1, method=1)
    # ours: open drawer (0.4, 0.6), press switch (0.7, 0.9) over 2 seeds; average over the two task means 0.5 and 0.8
    ours = by_label[("Ours (active)", "measured")]
    assert ours[:4] == ["1", "Ours (active)", "active camera (RGB-D)", ranked_budget.split(" · ", 1)[1]]
    assert [c.split(" [")[0] for c in ours[5:8]] == ["0.50", "0.80", "0.65"]
    assert ours[5].endswith("(10×2)") and ours[6].endswith("(10×2)") and ours[7].endswith("(2 tasks)")
    assert interval(ours[6])[0] < 0.8 < interval(ours[6])[1]
    assert ours[8].startswith("0.65 [")  # IQM of 0.4, 0.6, 0.7, 0.9: the middle two
    paper = by_label[("Ours (active)", "paper")]
    assert paper[3].startswith("the paper's: 40000 updates") and paper[5:] == ["0.50 ± 0.03", "0.85 ± 0.03",
                                                                                "0.68 (these 2 tasks)", ""]
    # C2F on one task and the submission are partial: their own block, not ranked, each row's budget its own
    partial = labelled(table_rows(md, "Table I", PARTIAL))
    assert table_rows(md, "Table I", PARTIAL)[0][0] == "Method"  # no Rank column
    c2f = partial[("C2F (front)", "measured")]
    assert c2f[1] == "front camera (RGB-D)" and c2f[4] == "–" and c2f[5].endswith("] (10×1)")
    assert c2f[6].startswith("0.50 [") and c2f[6].endswith("(1 task) ‡")
    low, high = interval(c2f[5])
    assert 0.1 <= low < 0.5 < high <= 0.9  # 5 of 10: bootstrapped from the count, no records needed
    sub = partial[("my_policy †", "measured")]
    assert sub[1] == "not declared" and sub[2].startswith("updates not recorded · demos not recorded")
    assert sub[5].startswith("0.20 [") and sub[6].endswith("‡") and ("my_policy †", "paper") not in partial
    assert "updates per row (Budget column) · demos per row (Budget column) · 1 training seed per task" in \
        section(md, "Table I").split(f"#### {PARTIAL}", 1)[1]
    t2 = labelled(table_rows(md, "Table II", PARTIAL))  # EL of rows with successes and no records: no interval
    assert t2[("C2F (front)", "measured")][4:] == ["–", "5.00 (10×1)", "5.00 ± 0.00 (1 task) ‡", "5.00"]
    assert labelled(table_rows(md, "Table II", RANKED), method=1)[("Ours (active)", "measured")][5:] == [
        "5.00 ± 0.00 (10×2)", "5.00 ± 0.00 (10×2)", "5.00 ± 0.00 (2 tasks)", "5.00"]
    assert table_rows(md, "Table II", RANKED)[1][0] == "–"  # no interval, no rank
    t3 = table_rows(md, "Table III", PARTIAL)
    assert t3[0][2] == "Episodes×seeds"
    assert t3[1] == ["C2F (front)", "measured", "10×1 (1 task) ‡", "0.0% / 0.0%", "N/A", "2.00 ± 0.00", "3.00 ± 0.00"]
    assert t3[2] == ["", "paper", "", "0.0% / 0.0%", "0.0% / 0.0%", "3.41 ± 2.28", "4.17 ± 2.74"]
    assert table_rows(md, "Table III", RANKED)[2] == ["", "paper", "", "3.5% / 6.9%", "6.8% / 25.1%", "1.64 ± 0.61",
                                                      "2.15 ± 1.03"]
    assert "No row of this profile carries these columns yet" in section(md, "What looking costs")
    assert "### Ablation" not in md and "### Demo count" not in md


@pytest.mark.usefixtures("one_seed_quick")
def test_known_intervals_marks_and_ranks(tmp_path):
    results = tmp_path / "results.csv"
    lb.upsert_rows(results, [row(method="ours", sr=0.0, el=10.0), row(method="bc_active", sr=0.1),
                             row(method="oracle", sr=1.0, el=3.0), row(method="c2f_front", sr=0.6, episodes=5),
                             row(method="c2f_wrist", sr=0.25)])
    md = lb.render(results, tmp_path).read_text()
    t1 = labelled(table_rows(md, "Table I", RANKED), method=1)
    assert t1[("Ours (active)", "measured")][5:7] == ["0.00 [0.00, 0.00] (10×1)", "0.00 [0.00, 0.00] (1 task)"]
    assert t1[("BC (active)", "measured")][5:7] == ["0.10 [0.00, 0.30] (10×1)", "0.10 [0.00, 0.30] (1 task)"]
    assert t1[("Oracle (full views)", "measured")][5:7] == ["1.00 [1.00, 1.00] (10×1)", "1.00 [1.00, 1.00] (1 task)"]
    # Oracle's [1, 1] is above the rest; Ours' [0, 0] touches BC's [0, 0.3]: they share rank 2; C2F (wrist)'s 2.5 of
    # 10 episodes is no count, so no interval and no rank, last
    assert [(r[0], r[1]) for r in table_rows(md, "Table I", RANKED)[1:] if r[4] == "measured"] == [
        ("1", "Oracle (full views)"), ("2", "BC (active)"), ("2", "Ours (active)"), ("–", "C2F (wrist)")]
    assert t1[("C2F (wrist)", "measured")][5] == "0.25 (10×1)"
    c2f = labelled(table_rows(md, "Table I", PARTIAL))[("C2F (front)", "measured")]  # 5 episodes: short, partial
    assert c2f[4].endswith("(5×1) ‡") and c2f[5].endswith("(1 task) ‡")
    t2 = labelled(table_rows(md, "Table II", RANKED), method=1)
    assert t2[("Ours (active)", "measured")][5] == "10.00 [10.00, 10.00] (10×1)"  # no success: every episode is 10
    ranks = {k[0]: r[0] for k, r in t2.items() if k[1] == "measured"}
    assert ranks == {"Oracle (full views)": "–", "BC (active)": "–", "C2F (wrist)": "–", "Ours (active)": "1"}


@pytest.fixture
def recorded(tmp_path):
    """results.csv whose rows have per-episode records: ours (3 of 10 succeed in 2 steps) and c2f_front (0 of 10)."""
    results = tmp_path / "lb" / "results.csv"
    r = math.radians
    ours = [episode(True, 2, viewpoints=((r(35), r(90)), (r(35), 0.0)), visibility=0.5)] * 3 + \
        [episode(False, 10, viewpoints=((r(35), r(90)), (r(35), 0.0)), visibility=0.5)] * 7
    fixed = [EpisodeRecord(**{**episode(False, 10).__dict__, "viewpoints": (), "initial_viewpoint": ()})] * 10
    lb.upsert_rows(results, [recorded_row(results, ours), recorded_row(results, fixed, method="c2f_front")])
    return results


@pytest.mark.usefixtures("one_seed_quick")
def test_records_give_the_intervals_and_the_looking_table(recorded):
    md = lb.render(recorded, recorded.parent).read_text()
    t1 = labelled(table_rows(md, "Table I", RANKED), method=1)
    t2 = labelled(table_rows(md, "Table II", RANKED), method=1)
    ours_sr, ours_el = t1[("Ours (active)", "measured")][5], t2[("Ours (active)", "measured")][5]
    assert ours_sr.startswith("0.30 [") and ours_el.startswith("7.60 [")  # EL: (3 * 2 + 7 * 10) / 10
    low, high = interval(ours_el)
    assert 2.0 <= low < 7.6 < high <= 10.0
    looking = {r[0]: r for r in table_rows(md, "What looking costs", RANKED)}
    assert looking["Method"][1:] == ["Camera travel (deg / episode)", "Views / episode", "Views per success",
                                     "Target visibility", "Episodes×seeds"]
    # every view is 90 deg of longitude from the last at theta 35 deg (the first from the reset view):
    # 2 asin(sin 35 sin 45) = 47.9 deg of arc; a success takes 2 views, a timeout 10
    leg = math.degrees(2 * math.asin(math.sin(math.radians(35)) * math.sin(math.radians(45))))
    ours = looking["Ours (active)"]
    low, high = interval(ours[1])
    assert ours[1].startswith(f"{(3 * 2 + 7 * 10) * leg / 10:.0f} [")
    assert round(2 * leg) <= low < high <= round(10 * leg)
    assert ours[2].startswith("7.60 [") and ours[3] == f"{(3 * 2 + 7 * 10) / 3:.1f}"
    assert ours[4] == "0.50 [0.50, 0.50]" and ours[5] == "10×1 (1 task)"
    assert looking["C2F (front)"][1:] == ["N/A", "10.00 [10.00, 10.00]", "no success", "1.00 [1.00, 1.00]",
                                          "10×1 (1 task)"]
    assert (recorded.parent / "figures" / "looking_quick.png").exists()
    data = pd.read_csv(recorded.parent / "figures" / "looking_quick.csv")
    assert len(data[(data.method == "Ours (active)") & (data.quantity == "travel")]) == 10
    assert len(data[(data.method == "Ours (active)") & (data.quantity == "visibility")]) == 3 * 2 + 7 * 10


@pytest.mark.usefixtures("one_seed_quick")
def test_sr_intervals_are_the_same_without_records(recorded):
    with_records = table_rows(lb.render(recorded, recorded.parent).read_text(), "Table I", RANKED)
    for f in (recorded.parent / "episodes").rglob("*.jsonl"):
        f.unlink()
    without = lb.render(recorded, recorded.parent).read_text()
    assert table_rows(without, "Table I", RANKED) == with_records  # rebuilt exactly from the count of successes
    assert labelled(table_rows(without, "Table II", RANKED), method=1)[("Ours (active)", "measured")][5] == \
        "7.60 (10×1)"
    assert not (recorded.parent / "figures" / "looking_quick.png").exists()  # removed: no records any more


def test_records_that_contradict_their_row_are_refused(recorded):
    df = pd.read_csv(recorded, dtype=str, keep_default_na=False)
    df.loc[df.method == "ours", "sr"] = "0.4"
    df.to_csv(recorded, index=False)
    with pytest.raises(lb.LeaderboardError, match="its episodes give sr = 0.3, its row 0.4; re-evaluate"):
        lb.render(recorded, recorded.parent)


def test_check_passes_on_a_fresh_render_and_names_every_hand_edit(recorded):
    out = recorded.parent
    lb.render(recorded, out)
    assert lb.check(recorded, out) == []
    md = out / "LEADERBOARD.md"
    good = md.read_text()
    md.write_text(good.replace("0.30 [", "0.35 [", 1))  # one cell edited by hand
    problems = lb.check(recorded, out)
    assert len(problems) == 1 and "LEADERBOARD.md: line" in problems[0] and "0.35 [" in problems[0]
    md.write_text(good)
    data = out / "figures" / "result_proportion_quick.csv"
    data.write_text(data.read_text().replace("0.3", "0.4", 1))
    (out / "figures" / "looking_quick.png").unlink()
    (out / "figures" / "viewpoints_quick_stale.png").write_bytes(b"")
    problems = lb.check(recorded, out)
    assert any("result_proportion_quick.csv: its data differs" in p for p in problems)
    assert any("looking_quick.png: generated from the data but not committed" in p for p in problems)
    assert any("viewpoints_quick_stale.png: committed but not generated" in p for p in problems)
    assert lb.main(["--results", str(recorded), "--check"]) == 1
    lb.render(recorded, out)  # regenerating repairs all of it, the stale figure included
    assert lb.check(recorded, out) == [] and lb.main(["--results", str(recorded), "--check"]) == 0


def test_a_redrawn_figure_is_caught(recorded):
    out = recorded.parent
    lb.render(recorded, out)
    png = out / "figures" / "result_proportion_quick.png"
    from matplotlib.figure import Figure
    fig = Figure(figsize=(4, 3.5))
    fig.add_subplot().bar([0, 1], [1.0, 0.2])
    fig.savefig(png, format="png", dpi=120)
    assert any("result_proportion_quick.png: differs from its regeneration" in p for p in lb.check(recorded, out))


def test_rendering_is_deterministic(recorded, tmp_path):
    first = lb.render(recorded, tmp_path / "a")
    second = lb.render(recorded, tmp_path / "b")
    assert first.read_bytes() == second.read_bytes()
    for f in sorted((tmp_path / "a" / "figures").iterdir()):
        assert f.read_bytes() == (tmp_path / "b" / "figures" / f.name).read_bytes(), f.name


def test_render_ablation_and_demo_tables_when_those_runs_exist(board):
    lb.upsert_rows(board, [row(method="ours_no_align", sr=0.3, demos=30), row(method="ours_no_aug_aux", sr=0.2),
                           row(method="ours_demos15", sr=0.4, demos=15)])
    md = lb.render(board, board.parent).read_text()
    ab = table_rows(md, "Ablation")
    assert ab[0] == ["Method", "Source", "align", "aug", "aux", "SR", "EF", "TO", "EL", "FI", "NI", "AIIG", "ASSIG"]
    assert ab[1] == ["Ours without align", "measured", "✗", "✓", "✓", "0.30", "0.20", "0.30", "5.00", "2.00",
                     "3.00", "0.100", "0.100"]
    assert ab[2] == ["", "paper", "✗", "✓", "✓", "0.34", "0.53", "0.14", "7.61", "4.33", "5.81", "0.046", "0.082"]
    assert ab[3][:5] == ["Ours without aug + aux", "measured", "✓", "✗", "✗"] and ab[4][0] == "Ours (active)"
    assert ab[4][5] == "0.65"  # ours averaged over its two tasks
    demo = table_rows(md, "Demo count")
    assert [r[2] for r in demo[1:]] == ["15", "15", "30", "30"]
    assert demo[2][3] == "0.51"
    assert "· 15 demos / 30 demos ·" in md.split("### Demo count", 1)[1]


def test_render_figures(board):
    lb.render(board, board.parent)
    figures = board.parent / "figures"
    assert sorted(p.name for p in figures.iterdir()) == ["compute.csv", "compute.png", "result_proportion_quick.csv",
                                                          "result_proportion_quick.png",
                                                          "viewpoints_quick_press_switch.csv",
                                                          "viewpoints_quick_press_switch.png"]
    assert all(p.read_bytes()[:4] == b"\x89PNG" for p in figures.glob("*.png"))
    assert b"Matplotlib" not in (figures / "result_proportion_quick.png").read_bytes()  # no version metadata
    assert pd.read_csv(figures / "result_proportion_quick.csv").columns.tolist() == [
        "method", "success", "timeout", "execution failure"]
    assert temp_files(figures) == []
    assert "figures/result_proportion_quick.png" in (board.parent / "LEADERBOARD.md").read_text()


def test_main_regenerates_and_reports_errors(board, capsys):
    assert lb.main(["--results", str(board)]) == 0
    assert (board.parent / "LEADERBOARD.md").exists()
    board.write_text("garbage\n1,2\n")
    assert lb.main(["--results", str(board)]) == 2
    assert "leaderboard:" in capsys.readouterr().err
    assert lb.main(["--schema"]) == 0 and "| `run_id` | str |" in capsys.readouterr().out


def test_module_entry_point(board):
    out = subprocess.run([sys.executable, "-m", "ota_skill.leaderboard", "--results", str(board)],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "LEADERBOARD.md" in out.stdout


ROOT = Path(__file__).parents[1]
RESULTS_PAGE = ROOT / "docs" / "results.md"


def test_readme_tables_are_rebuilt_from_their_files_and_a_stale_cell_is_caught(tmp_path):
    from ota_skill.leaderboard import readme
    from ota_skill.leaderboard.cli import GENERATED_DOCS
    assert all(readme.check_readme(ROOT / name, ROOT) == [] for name in GENERATED_DOCS)
    copy = tmp_path / "results.md"
    text = RESULTS_PAGE.read_text()
    first = text.split("<!-- table: levers", 1)[1].splitlines()[3]  # the levers table's first row
    cells = first.split("|")
    cells[4] = " 9.99 "  # its NBV ROI score, stale
    copy.write_text(text.replace(first, "|".join(cells), 1))
    assert readme.check_readme(copy, ROOT) == ["levers"]
    written = readme.write_readme(copy, ROOT)
    assert written == ["outcomes", "standard_compute", "standard_before", "fit", "fit_weights", "waypoint_offset",
                       "fit_recipe_seeds", "fit_recipe", "levers", "scale", "phases", "updates", "seeds", "seed_grid",
                       "measurements"]
    assert readme.check_readme(copy, ROOT) == [] and copy.read_text() == RESULTS_PAGE.read_text()
    copy.write_text("<!-- table: nope -->\n| a |\n<!-- end table -->\n")
    with pytest.raises(ValueError, match="unknown generated tables"):
        readme.check_readme(copy, ROOT)


def test_updates_table_reads_the_plain_curves_only_and_averages_them(tmp_path):
    import json

    from ota_skill.leaderboard import readme

    def point(updates, sr, ef=0.0):
        return {"updates": updates, "eval/sr": sr, "eval/ef": ef, "nbp/final/voxel_within_1": 0.5,
                "nbp/other/voxel_within_1": 0.25}

    (tmp_path / "press_switch__ours__quick-400.curve.json").write_text(json.dumps([point(200, 0.2), point(400, 0.6)]))
    (tmp_path / "open_drawer__ours__quick-400.curve.json").write_text(
        json.dumps([point(200, 0.0), point(400, 0.1, 0.5)]))
    (tmp_path / "open_drawer__ours__quick-400-tau0.05.curve.json").write_text(json.dumps([point(200, 1.0)]))
    (tmp_path / "press_switch__ours__quick-400-seed1.curve.json").write_text(
        json.dumps([point(200, 0.1), point(400, 0.2)]))
    (tmp_path / "open_drawer__c2f_front__quick-400.curve.json").write_text(json.dumps([point(400, 0.3)]))
    lines = readme.updates_table(tmp_path).splitlines()
    assert lines[0].startswith("| task | method | seed | SR at 200 | SR at 400 | EF at the last |") and len(lines) == 8
    assert "| open_drawer | C2F (front) | 0 |  | 0.30 | 0.00 | 0.50 / 0.25 |" in lines
    assert "| mean over 1 task | C2F (front) |  |  | 0.30 | 0.00 |  |" in lines
    assert "| open_drawer | Ours (active) | 0 | 0.00 | 0.10 | 0.50 | 0.50 / 0.25 |" in lines
    assert "| press_switch | Ours (active) | 1 | 0.10 | 0.20 | 0.00 | 0.50 / 0.25 |" in lines
    # a task's seeds averaged first
    assert lines[-1] == "| mean over 2 tasks | Ours (active) |  | 0.08 | 0.25 | 0.25 |  |"


def test_seeds_table_puts_each_variant_on_one_row_with_a_column_per_seed(tmp_path):
    import json

    from ota_skill.leaderboard import readme

    def curve(sr, ef=0.0, nbp=0.5):
        return json.dumps([{"updates": 100, "eval/sr": 1.0, "eval/ef": 0.0, "nbp/voxel_within_1": 0.0},
                           {"updates": 200, "eval/sr": sr, "eval/ef": ef, "nbp/voxel_within_1": nbp}])

    (tmp_path / "press_switch__ours__quick-200.curve.json").write_text(curve(0.2))
    (tmp_path / "press_switch__ours__quick-200-seed1.curve.json").write_text(curve(0.1, 0.4, 0.25))
    (tmp_path / "press_switch__ours__quick-200-nbp_margin_lambda1.0-seed1.curve.json").write_text(curve(0.5))
    (tmp_path / "open_drawer__bc_active__quick-200-seed1.curve.json").write_text(curve(0.3))
    lines = readme.seeds_table(tmp_path).splitlines()
    assert lines[0] == ("| task | method | variant | updates | SR seed 0 | SR seed 1 | mean SR | mean EF "
                        "| mean NBP within one voxel |") and len(lines) == 5
    assert lines[2] == "| open_drawer | BC (active) | quick | 200 |  | 0.3 | 0.30 | 0.00 | 0.50 |"
    assert lines[3] == "| press_switch | Ours (active) | nbp_margin_lambda1.0 | 200 |  | 0.5 | 0.50 | 0.00 | 0.50 |"
    assert lines[4] == "| press_switch | Ours (active) | quick | 200 | 0.2 | 0.1 | 0.15 | 0.20 | 0.38 |"  # last check
    (tmp_path / "notes.curve.json").write_text(curve(0.0))
    with pytest.raises(ValueError, match="not a learning curve's name"):
        readme.seeds_table(tmp_path)


def test_seed_grid_table_averages_each_task_over_its_seeds_then_the_tasks(tmp_path):
    from ota_skill.leaderboard import readme
    rows = [("ours", "press_switch", 0, 0.2, 0.0), ("ours", "press_switch", 1, 0.0, 0.2),
            ("ours", "open_drawer", 0, 0.5, 0.5), ("ours", "open_drawer", 1, 0.3, 0.1),
            ("bc_active", "press_switch", 0, 0.8, 0.0), ("bc_active", "open_drawer", 0, 0.0, 1.0),
            ("scripted_waypoints", "open_drawer", 0, 1.0, 0.0)]
    pd.DataFrame(rows, columns=["method", "task", "seed", "sr", "ef"]).to_csv(tmp_path / "r.csv", index=False)
    lines = readme.seed_grid_table(tmp_path / "r.csv").splitlines()
    assert lines[0] == "| method | open_drawer | press_switch | mean | mean EF | seeds |" and len(lines) == 4
    assert lines[2] == "| Ours (active) | 0.40 (0.3-0.5) | 0.10 (0.0-0.2) | 0.25 | 0.20 | 2 |"
    assert lines[3] == "| BC (active) | 0.00 (0.0-0.0) | 0.80 (0.8-0.8) | 0.40 | 0.50 | 1 |"
    pd.DataFrame(rows[:-2], columns=["method", "task", "seed", "sr", "ef"]).to_csv(tmp_path / "r.csv", index=False)
    with pytest.raises(ValueError, match=r"bc_active has no rows for \['open_drawer'\]"):
        readme.seed_grid_table(tmp_path / "r.csv")


def test_rounding_is_half_up_from_the_decimal_form_and_the_worst_camera_rule():
    from ota_skill.leaderboard import fit_tables, readme
    from ota_skill.leaderboard.paper import read_paper_results
    assert [fit_tables.half_up(x, 2) for x in (0.075, 0.0125, 0.625, 2.205)] == ["0.08", "0.01", "0.63", "2.21"]
    worst = readme.worst_cameras(read_paper_results())
    assert worst["meat_off_grill"] == ("overhead", "wrist") and worst["press_switch"] == ()
    assert worst["unplug_charger"] == ("front",) and set(worst) == set(TASKS)


def test_fit_table_gives_each_check_s_fit_and_sr_and_the_training_scenes_at_the_end(tmp_path):
    import json

    from ota_skill.leaderboard import fit_tables

    def check(updates, train, sr, end=False):
        row = {"updates": updates, "fit/train/nbp/voxel_within_1": train, "fit/heldout/nbp/voxel_within_1": 0.5,
               "fit/train/nbp/rotation_error_deg": 4.6, "fit/train/nbv/voxel_within_1": 1.0, "eval/sr": sr}
        return {**row, "train_scenes/sr": 0.7} if end else row

    (tmp_path / "open_drawer__c2f_front__quick-1000-ce_lambda10.0-roi_label_jitterfalse.curve.json").write_text(
        json.dumps([check(500, 0.875, 0.4), check(1000, 0.99, 0.7, end=True)]))
    (tmp_path / "open_drawer__ours__quick-1000-ce_lambda10.0-seed2.curve.json").write_text(
        json.dumps([{**check(1000, 1.0, 0.6, end=True), "fit/train/nbv/first/phi_within_1": 0.25}]))
    table = fit_tables.fit_table(tmp_path).splitlines()
    assert table[0] == "| task | method | variant | seed | at 500 | at 1000 | SR on the training scenes |"
    assert table[2] == ("| open_drawer | C2F (front) | ce_lambda10.0-roi_label_jitterfalse | 0 | 0.88 / 0.50, "
                        "5 deg, ROI 1.00; SR 0.4 | 0.99 / 0.50, 5 deg, ROI 1.00; SR 0.7 | 0.7 |")
    assert table[3] == ("| open_drawer | Ours (active) | ce_lambda10.0 | 2 |  | 1.00 / 0.50, 5 deg, ROI 1.00, "
                        "view 1 0.25; SR 0.6 | 0.7 |")
    (tmp_path / "not_a_curve.curve.json").write_text("[]")
    with pytest.raises(ValueError, match="not a learning curve"):
        fit_tables.fit_table(tmp_path)


def test_fit_seeds_table_sums_each_variant_up_over_its_seeds(tmp_path):
    import json

    from ota_skill.leaderboard import fit_tables

    def check(updates, train, sr, rotation=4.0, scenes=None):
        row = {"updates": updates, "fit/train/nbp/voxel_within_1": train, "fit/heldout/nbp/voxel_within_1": train - 0.1,
               "fit/train/nbp/rotation_error_deg": rotation, "fit/train/nbp/gripper": 1.0, "eval/sr": sr}
        return row if scenes is None else {**row, "train_scenes/sr": scenes}

    for seed, curve in ((0, [check(250, 0.9, 0.2), check(500, 0.8, 0.5), check(1000, 1.0, 0.9, 2.0, 1.0)]),
                        (1, [check(250, 0.7, 0.4), check(500, 0.9, 0.6), check(1000, 0.96, 0.7, 6.0, 0.8)])):
        tag = f"-seed{seed}" if seed else ""
        (tmp_path / f"press_switch__c2f_front__quick-1000-recipe{tag}.curve.json").write_text(json.dumps(curve))
    (tmp_path / "press_switch__c2f_front__quick-1000-recipe-demo_shift0.05.curve.json").write_text(
        json.dumps([check(250, 0.5, 0.1), check(1000, 0.99, 1.0, scenes=0.9)]))
    table = fit_tables.fit_seeds_table(tmp_path).splitlines()
    assert table[0] == ("| task | method | variant | seeds | fit at 1000: train / held-out | rotation (deg) | gripper "
                        "| largest fall | SR at 250 | SR at 1000 | SR on the training scenes |")
    assert table[2] == ("| press_switch | C2F (front) | recipe | 0 1 | 0.98 (0.96) / 0.88 (0.86) | 4.0 (6.0) | "
                        "1.00 (1.00) | 0.10 | 0.30 (0.2-0.4) | 0.80 (0.7-0.9) | 0.90 (0.8-1.0) |")
    assert table[3].startswith("| press_switch | C2F (front) | recipe-demo_shift0.05 | 0 | 0.99 (0.99) / 0.89 (0.89)")
    assert table[3].endswith("| 0.00 | 0.10 (0.1-0.1) | 1.00 (1.0-1.0) | 0.90 (0.9-0.9) |")


def test_waypoint_offset_table_gives_the_median_and_the_share_far_off_per_start(tmp_path):
    from ota_skill.leaderboard import fit_tables

    pd.DataFrame({"seed": [0, 0, 1, 1], "start": ["none", "-y", "none", "-y"], "target_cm": [0.7, 13.2, 0.9, 1.9],
                  "roi_cm": [3.5, 16.0, 3.0, 4.0], "tool_off_cm": [0.0, 1.0, 0.0, 1.0]}).to_csv(
        tmp_path / "open_drawer__c2f_front__quick-1000-recipe.csv", index=False)
    table = fit_tables.waypoint_offset_table(tmp_path).splitlines()
    assert table[0] == "| task | method | variant | scenes | none | -y |"
    assert table[2] == "| open_drawer | C2F (front) | recipe | 2 | 0.8 (0.0) | 7.6 (0.5) |"
    (tmp_path / "notes.csv").write_text("a\n")
    with pytest.raises(ValueError, match="not a run's name"):
        fit_tables.waypoint_offset_table(tmp_path)
