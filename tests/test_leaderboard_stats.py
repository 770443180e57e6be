"""Leaderboard statistics and layout on tiny hand-made rows: ranks shared by overlapping intervals, the blocks (a
privileged row and a partial row kept out of the ranking) with their budget lines, what each row observes, the
probability of improvement, the compute table from rows at several update counts, the grid block, an export
against its source row."""
import json
import math

import pandas as pd
import pytest

from ota_skill import leaderboard as lb
from ota_skill.evaluation.metrics import EpisodeRecord
from ota_skill.leaderboard.aggregates import aggregate, improvement, interval_ranks
from ota_skill.leaderboard.compute import compute_points, main_rows
from ota_skill.leaderboard.exports import first_targets_alike
from ota_skill.leaderboard.task_means import method_cells
from ota_skill.names import TASKS
from tests.test_leaderboard import (
    PARTIAL,
    PRIVILEGED,
    RANKED,
    episode,
    labelled,
    recorded_row,
    row,
    section,
    table_rows,
)

pytestmark = pytest.mark.usefixtures("one_seed_quick")


def outcomes(successes: int, n: int = 10) -> list[EpisodeRecord]:
    """`n` recorded episodes, the first `successes` of them succeeding in 3 steps."""
    return [episode(True, 3)] * successes + [episode(False, 10)] * (n - successes)


# ---- ranks -----------------------------------------------------------------------------------------

def test_a_rank_counts_the_rows_whose_interval_lies_wholly_above():
    # A above everything; B and C overlap; D touches C (touching ends overlap), below B; E apart below; F without
    spans = [(0.8, 0.9), (0.4, 0.6), (0.3, 0.45), (0.1, 0.3), (0.0, 0.05), None]
    assert interval_ranks(spans, higher_is_better=True) == ["1", "2", "2", "3", "5", "–"]
    assert interval_ranks([(0.4, 0.6), (0.1, 0.3)], True) == ["1", "2"]
    # a third row overlapping both does not join them: the second is still measurably below the first
    assert interval_ranks([(0.4, 0.6), (0.1, 0.3), (0.25, 0.45)], True) == ["1", "2", "1"]
    # a wide interval at the bottom is not below a narrow one at the top, so nothing ranks it down
    assert interval_ranks([(0.7, 0.8), (0.0, 0.75), (0.2, 0.3)], True) == ["1", "1", "2"]


def test_ranks_compare_the_printed_ends_and_lower_is_better_for_episode_length():
    assert interval_ranks([(0.101, 0.2), (0.05, 0.104)], True) == ["1", "1"]  # 0.10 and 0.10 as printed: they touch
    assert interval_ranks([(0.106, 0.2), (0.05, 0.104)], True) == ["1", "2"]  # 0.11 > 0.10
    assert interval_ranks([(3.0, 4.0), (9.0, 10.0), (3.5, 9.5)], False) == ["1", "2", "1"]
    assert interval_ranks([(3.0, 4.0), (9.0, 10.0)], False) == ["1", "2"]  # the shorter episodes rank first


# ---- blocks ----------------------------------------------------------------------------------------

@pytest.fixture
def blocks_board(tmp_path):
    """Two tasks: ours and BC everywhere (BC clearly better), C2F (front) on one task, a privileged submission
    with a manifest, all with records."""
    results = tmp_path / "leaderboard" / "results.csv"
    rows = []
    for task in ("open_drawer", "press_switch"):
        rows.append(recorded_row(results, outcomes(1), task=task))
        rows.append(recorded_row(results, outcomes(9), method="bc_active", task=task))
        rows.append(recorded_row(results, outcomes(10), method="oracle_like", task=task, submission=True, updates=0,
                                 demos=0, device="cpu: 2 cores, 2 torch threads",
                                 notes="privileged: reads the simulator; seeds: public"))
    rows.append(recorded_row(results, outcomes(5), method="c2f_front", task="press_switch"))
    lb.upsert_rows(results, rows)
    folder = results.parent / "submissions" / "oracle_like"
    folder.mkdir(parents=True)
    (folder / "submission.json").write_text(json.dumps({"name": "oracle_like", "camera_set": "front+wrist",
                                                        "privileged": True, "observations": ["segmentation"]}))
    return results


def test_privileged_and_partial_rows_have_blocks_of_their_own_with_true_budget_lines(blocks_board):
    md = lb.render(blocks_board, blocks_board.parent).read_text()
    ranked = table_rows(md, "Table I", RANKED)
    assert [(r[0], r[1]) for r in ranked if r[4] == "measured"] == [("1", "BC (active)"), ("2", "Ours (active)")]
    privileged = labelled(table_rows(md, "Table I", PRIVILEGED))
    row_ = privileged[("oracle_like †", "measured")]
    assert row_[1] == "front + wrist cameras (RGB-D) + segmentation + simulator state"  # the manifest, the notes
    assert row_[2].startswith("updates not recorded · demos not recorded · 1 training seed per task")
    assert row_[6].startswith("1.00 [1.00, 1.00] (2 tasks)")  # the best score, and still not ranked
    partial = labelled(table_rows(md, "Table I", PARTIAL))
    assert partial[("C2F (front)", "measured")][6].endswith("(1 task) ‡")
    # each block's budget line holds for its rows only: the privileged block's device is its own
    table_1 = section(md, "Table I")
    lines = {b: table_1.split(f"#### {b}", 1)[1].splitlines()[2] for b in (RANKED, PRIVILEGED, PARTIAL)}
    assert lines[RANKED] == ("profile `quick` · 100 updates · 30 demos · 1 training seed per task · "
                             "10 episodes per seed · device cpu")
    assert lines[PRIVILEGED] == ("profile `quick` · updates not recorded · demos not recorded · 1 training seed "
                                 "per task · 10 episodes per seed · device cpu: 2 cores, 2 torch threads")
    assert lines[PARTIAL].startswith("profile `quick` · 100 updates · 30 demos")
    for title in ("Table II", "Table III", "What looking costs"):  # every table keeps the privileged row apart
        assert "oracle_like †" not in str(table_rows(md, title, RANKED))
        assert "oracle_like †" in str(table_rows(md, title, PRIVILEGED))


def test_probability_of_improvement_names_ours_against_each_fixed_camera(blocks_board):
    lb.upsert_rows(blocks_board, [recorded_row(blocks_board, outcomes(1), method="c2f_front", task="open_drawer")])
    md = lb.render(blocks_board, blocks_board.parent).read_text()
    ours = table_rows(md, "Probability of improvement")
    assert ours[0] == ["Ours (active) over", "P(Ours > it)", "tasks", "Ours is"]
    # open drawer: 1 vs 1 success (a tie, 1/2), press switch: 1 vs 5 (0): P = 1/4
    assert ours[1][0] == "C2F (front)" and ours[1][1].startswith("0.25 [") and ours[1][2:] == ["2", "not told apart"]
    matrix = section(md, "Probability of improvement").strip().split("\n\n")[-1].splitlines()
    assert matrix[0] == "| P(row > column) | C2F (front) | BC (active) | Ours (active) |"
    bc = matrix[3].split(" | ")
    assert bc[0] == "| BC (active)" and bc[2] == "–" and bc[3] == "1.00 [1.00, 1.00] |"  # 9 of 10 against 1 of 10


def test_improvement_is_rliable_on_the_seeds_scores(tmp_path):
    results = tmp_path / "results.csv"
    # task A: ours seeds 0.2, 0.4 vs bc 0.4: pairs (0.2 < 0.4) 0, (0.4 = 0.4) 1/2 -> 1/4; task B: 0.5 vs 0.1 -> 1
    rows = [recorded_row(results, outcomes(2), task="open_drawer", seed=0, run_id="ours_od_0"),
            recorded_row(results, outcomes(4), task="open_drawer", seed=1, run_id="ours_od_1"),
            recorded_row(results, outcomes(5), task="press_switch"),
            recorded_row(results, outcomes(4), method="bc_active", task="open_drawer"),
            recorded_row(results, outcomes(1), method="bc_active", task="press_switch")]
    lb.upsert_rows(results, rows)
    df = lb.read_results(results)
    records = lb.read_records(df, results)
    ours = aggregate(method_cells(df, "ours", False, "sr", records), "ours")
    bc = aggregate(method_cells(df, "bc_active", False, "sr", records), "bc")
    imp = improvement(ours, bc)
    assert imp.probability == pytest.approx((0.25 + 1.0) / 2) and imp.tasks == 2
    assert imp.interval[0] <= imp.probability <= imp.interval[1]
    assert improvement(bc, ours).probability == pytest.approx(1 - imp.probability)
    # the IQM pools the three runs of ours (0.2, 0.4, 0.5): int(3 / 4) = 0 dropped at each end, so their mean
    assert ours.iqm == pytest.approx(1.1 / 3) and ours.mean == pytest.approx((0.3 + 0.5) / 2)


# ---- compute, the key with updates, the grid block ----------------------------------------------------

def test_rows_of_one_run_at_several_update_counts_coexist_and_make_the_compute_table(tmp_path):
    results = tmp_path / "leaderboard" / "results.csv"
    rows = [row(method=m, task=t, sr=sr, updates=u, run_id=f"{m[:4]}{t[:3]}{u}")
            for m, base in (("ours", 0.1), ("c2f_front", 0.0)) for t in ("open_drawer", "press_switch")
            for u, sr in ((200, base), (800, base + 0.2), (3200, base + 0.4))]
    lb.upsert_rows(results, rows)
    df = lb.read_results(results)
    assert len(df) == 12  # the same (method, task, seed, profile) at three update counts
    lb.upsert_rows(results, [row(method="ours", task="open_drawer", sr=0.9, updates=800, run_id="again")])
    df = lb.read_results(results)
    assert len(df) == 12 and df[(df.method == "ours") & (df.updates == 800) & (df.task == "open_drawer")].sr.item() \
        == 0.9  # a rerun at one count replaces that row only
    assert sorted(main_rows(df).updates.unique()) == [3200]  # Tables I-III: each run's row at its most updates
    points = compute_points(df, {})
    ours = points[(points.method == "ours") & (points.source == "measured")]
    assert ours.updates.tolist() == [200, 800, 3200] and ours.tasks.tolist() == [2, 2, 2]
    assert ours.sr.tolist() == pytest.approx([0.1, (0.9 + 0.3) / 2, 0.5])
    paper = points[points.source == "paper"].set_index("method")
    assert paper.loc["ours", "updates"] == 40000 and paper.loc["ours", "sr"] == lb.PAPER["sr"]["ours"]["avg"][0]
    md = lb.render(results, results.parent).read_text()
    compute = md.split("## How each method grows with compute", 1)[1]
    table = [r for r in compute.splitlines() if r.startswith("|")]
    assert table[0] == "| Method | Profile | SR at 200 updates | SR at 800 updates | SR at 3200 updates | " \
                       "paper at 40000 updates |"
    assert table[2].startswith("| C2F (front) | `quick` | 0.00 [0.00, 0.00] (2×1) | 0.20 [") and \
        table[2].endswith("| 0.50 |")
    assert table[3].startswith("| Ours (active) | `quick` | 0.10 [") and "0.60 [" in table[3]
    assert "3200 updates · 30 demos" in section(md, "Table I")  # the tables show the end of training
    data = pd.read_csv(results.parent / "figures" / "compute.csv")
    assert list(data.columns) == ["method", "profile", "updates", "source", "tasks", "seeds", "sr", "low", "high",
                                  "fit_train", "fit_heldout", "fit_rotation_deg", "fit_gripper", "train_scenes_sr"]
    assert (results.parent / "figures" / "compute.png").exists()
    assert "fit " not in compute  # no row scored its fit
    fits = (("open_drawer", 0.9, 0.7), ("press_switch", 1.0, 0.8))
    lb.upsert_rows(results, [row(method="ours", task=t, sr=0.5, updates=3200, run_id=f"fit{t[:3]}", fit_train=ft,
                                 fit_heldout=fh) for t, ft, fh in fits])
    compute = lb.render(results, results.parent).read_text().split("## How each method grows with compute", 1)[1]
    ours = next(r for r in compute.splitlines() if r.startswith("| Ours (active) | `quick`"))
    assert ours.split(" | ")[4].endswith("(2×1); fit 0.95/0.75") and "; fit" not in ours.split(" | ")[2]
    assert "`fit a/b`" in compute and "deg" not in compute and "training scenes" not in compute
    more = (("open_drawer", 2.0, 1.0, 0.7), ("press_switch", 4.2, 0.9, 1.0))  # the fit's rotation and gripper, SR
    lb.upsert_rows(results, [row(method="ours", task=t, sr=0.5, updates=3200, run_id=f"fit{t[:3]}", fit_train=ft,
                                 fit_heldout=fh, fit_rotation_deg=deg, fit_gripper=grip, train_scenes_sr=scenes)
                             for (t, ft, fh), (_, deg, grip, scenes) in zip(fits, more, strict=True)])
    lb.upsert_rows(results, [row(method="c2f_front", task="press_switch", updates=800, run_id="c2fscenes",
                                 train_scenes_sr=0.25)])  # training scenes without fit scores
    compute = lb.render(results, results.parent).read_text().split("## How each method grows with compute", 1)[1]
    ours = next(r for r in compute.splitlines() if r.startswith("| Ours (active) | `quick`"))
    assert ours.split(" | ")[4].endswith("(2×1); fit 0.95/0.75, 3.1 deg, gripper 0.95; training scenes 0.85")
    assert "deg" not in ours.split(" | ")[2] and "training scenes" not in ours.split(" | ")[3]
    c2f = next(r for r in compute.splitlines() if r.startswith("| C2F (front) | `quick`"))
    assert c2f.split(" | ")[3].endswith("(2×1); training scenes 0.25") and "fit" not in c2f  # the row that has it
    assert "`deg` and `gripper`" in compute and "`training scenes`" in compute
    data = pd.read_csv(results.parent / "figures" / "compute.csv").set_index(["method", "updates"])
    assert data.loc[("ours", 3200), ["fit_rotation_deg", "fit_gripper", "train_scenes_sr"]].tolist() == \
        pytest.approx([3.1, 0.95, 0.85])


def test_the_docs_standard_compute_table_is_the_compute_section_at_standard(tmp_path):
    from ota_skill.leaderboard import readme
    results = tmp_path / "leaderboard" / "results.csv"
    lb.upsert_rows(results, [row(method="c2f_front", profile="quick", sr=0.3, updates=250)])
    with pytest.raises(ValueError, match="no rows at profile standard"):
        readme.standard_compute_table(results)
    lb.upsert_rows(results, [row(task=t, sr=sr, updates=u, profile="standard", run_id=f"o{t[:3]}{u}")
                             for t in ("open_drawer", "press_switch") for u, sr in ((250, 0.1), (1000, 0.3))])
    table = readme.standard_compute_table(results).splitlines()
    compute = lb.render(results, results.parent).read_text().split("## How each method grows with compute", 1)[1]
    assert len(table) == 3 and table[2].startswith("| Ours (active) | `standard` | 0.10 [")
    assert table[0] in compute and table[2] in compute and "| C2F (front) | `quick` |" in compute


def test_today_s_results_read_unchanged_with_updates_in_the_key():
    assert lb.RESULTS_KEY == lb.RUN_KEY + ("updates",)
    assert lb.VIEWPOINTS_UNIQUE == lb.RUN_KEY + ("episode", "step")
    df = lb.read_results(lb.__file__.replace("ota_skill/leaderboard/__init__.py", "leaderboard/results.csv"))
    assert not df.duplicated(list(lb.RESULTS_KEY)).any()
    # a profile without checkpoint evaluations (quick) has one row per run, every one in Tables I-III; the
    # checkpoint rows of one with them (standard) leave one row per run there, the one at its most updates
    quick = df[df.profile == "quick"]
    assert len(main_rows(quick)) == len(quick) and not quick.duplicated(list(lb.RUN_KEY)).any()
    assert not main_rows(df).duplicated(list(lb.RUN_KEY)).any()


def test_a_grid_of_more_seeds_is_a_block_of_its_own(tmp_path):
    results = tmp_path / "leaderboard" / "results.csv"
    lb.upsert_rows(results, [row()])
    grid = tmp_path / "grid" / "four.csv"
    lb.upsert_rows(grid, [recorded_row(grid, outcomes(k), method=m, task=t, seed=s, run_id=f"{m[:4]}{t[:4]}{s}")
                          for m, k in (("ours", 10), ("c2f_front", 0)) for t in ("open_drawer", "press_switch")
                          for s in range(4)])
    md = lb.render(results, results.parent, grids=[grid]).read_text()
    title = "Table I with 4 training seeds on 2 tasks (open_drawer, press_switch)"
    assert f"### {title}" in md and f"From `{grid.as_posix()}`" in md
    rows = table_rows(md, title, RANKED)
    assert [(r[0], r[1]) for r in rows if r[4] == "measured"] == [("1", "Ours (active)"), ("2", "C2F (front)")]
    assert rows[1][5].endswith("(10×4)") and "4 training seeds per task" in rows[1][3]
    poi = section(md, title).split("#### Probability of improvement (SR)", 1)[1]
    assert "| C2F (front) | 1.00 [1.00, 1.00] | 2 | better |" in poi
    assert lb.check(results, results.parent, grids=[grid]) == []


# ---- an export against its source row ----------------------------------------------------------------

def moved(records: list[EpisodeRecord], dx: float) -> list[EpisodeRecord]:
    """The records with env seeds 0.. and every gripper target at one place, `dx` m along x."""
    return [EpisodeRecord(**{**r.__dict__, "env_seed": i,
                             "targets": ((0.1 + dx, 0.0, 0.2, 1, 0, 0, 0, 1),) * r.length})
            for i, r in enumerate(records)]


def test_first_targets_tell_the_same_weights_from_others():
    a = moved(outcomes(3), 0.0)
    assert first_targets_alike(a, moved(outcomes(3), 0.0005)) == (10, 10)
    assert first_targets_alike(a, moved(outcomes(3), 0.01)) == (0, 10)
    assert first_targets_alike(a, [EpisodeRecord(**{**r.__dict__, "env_seed": 99}) for r in a]) == (0, 0)


@pytest.mark.parametrize("dx, successes, says", [
    (0.0, 3, "they agree, episode for episode"),
    (0.0, 5, "the same policy (every first gripper target alike), evaluated by other code"),
    (0.05, 5, "10 of 10 episodes' first gripper targets differ (same env seeds), so the export holds other weights"),
])
def test_an_export_is_compared_with_the_row_of_the_run_it_names(tmp_path, dx, successes, says):
    results = tmp_path / "leaderboard" / "results.csv"
    run = {"method": "c2f_front", "task": "press_switch", "seed": 0, "profile": "quick", "updates": 100,
           "config": {"demos": 30}}
    lb.upsert_rows(results, [
        row(task="open_drawer"),  # a second task: the export and its source are partial
        recorded_row(results, moved(outcomes(3), 0.0), method="c2f_front"),
        recorded_row(results, moved(outcomes(successes), dx), method="my_export", submission=True, updates=0, demos=0)])
    folder = results.parent / "submissions" / "my_export"
    folder.mkdir(parents=True)
    (folder / "submission.json").write_text(json.dumps({"name": "my_export", "camera_set": "front"}))
    (folder / "run.json").write_text(json.dumps(run))
    md = lb.render(results, results.parent).read_text()
    note = next(ln for ln in section(md, "Table I").splitlines() if ln.startswith("- my_export †"))
    assert "is the export of C2F (front) on press_switch (training seed 0, profile `quick`, 100 updates" in note
    assert f"SR {successes / 10:.2f} (run `my_exportpre`" in note and says in note
    export = labelled(table_rows(md, "Table I", PARTIAL))[("my_export †", "measured")]
    assert export[1] == "front camera (RGB-D)" and export[2].startswith("100 updates (its run.json) · 30 demos")


def test_every_task_of_the_suite_gets_a_column_and_the_paper_average_over_all_eight(tmp_path):
    results = tmp_path / "results.csv"
    lb.upsert_rows(results, [row(task=t, sr=0.5) for t in TASKS])
    ours = labelled(table_rows(lb.render(results, tmp_path).read_text(), "Table I", RANKED), method=1)
    assert ours[("Ours (active)", "paper")][-2] == "0.76 ± 0.15" and not math.isnan(float(
        ours[("Ours (active)", "measured")][-1].split(" ")[0]))


def test_bench_compares_a_run_with_its_row_at_the_most_updates_not_its_checkpoints(tmp_path):
    from types import SimpleNamespace

    from ota_skill.benchmark.grid import outdated
    results = tmp_path / "results.csv"
    lb.upsert_rows(results, [row(updates=200, run_id="checkpoint"), row(updates=800, run_id="final")])

    def run(run_id: str) -> SimpleNamespace:
        return SimpleNamespace(method="ours", task="press_switch", seed=0, profile="quick", run_id=lambda: run_id,
                               code_version=lambda: "0123456789ab.ba9876543210")
    assert outdated(results, [run("final")]) == []
    assert outdated(results, [run("other")]) == ["ours/press_switch/seed0/quick: config, episodes or task version"]
