"""A submission's evaluation: resumable from its per-episode records, on public or hidden seeds, its run id
standing for every file of the folder."""

import pytest
import torch
from safetensors.torch import save_file

from ota_skill.bench import main as bench_main
from ota_skill.evaluation import episodes
from ota_skill.leaderboard import read_results
from ota_skill.protocol import eval_seeds
from ota_skill.submissions import fingerprint, read_manifest
from ota_skill.submissions import seeds as seed_sets
from ota_skill.submissions.evaluation import partial_path, run_id
from tests.submission_kit import edit_manifest, make_submission, results_with_a_row

DIVE = "return torch.tensor([[0.0, 0.0, -0.1, 0.0, 1.0, 0.0, 0.0, 1.0]])"
"""An act body inside the workspace box but below the table: the episode ends at once (an execution failure)."""
COUNTED_RESET = """cls = type(self)
cls.resets = getattr(cls, 'resets', 0) + 1
if cls.resets == 3:
    os._exit(1)"""
"""A reset body that dies on its process's third reset (the class, and so its count, lives as long as the process;
the sandbox leaves a policy no other way to tell a test what it did)."""


def bench(sub, tmp_path, *extra) -> int:
    return bench_main(["--submission", str(sub), "--tasks", "press_switch", "--seeds", "1", "--profile", "smoke",
                       "--results", str(tmp_path / "lb" / "results.csv"), "--runs", str(tmp_path / "runs"), *extra])


def test_an_interrupted_evaluation_resumes_from_its_records(tmp_path, capsys):
    sub = make_submission(tmp_path / "sub", reset=COUNTED_RESET, act=DIVE)
    results = tmp_path / "lb" / "results.csv"
    before = results_with_a_row(results)
    assert bench(sub, tmp_path, "--episodes", "2") == 2  # resets: validate's, episode 0's, episode 1's (fatal)
    assert "episode 1, step 0, reset(): the policy process died: it exited with code 1" in capsys.readouterr().err
    assert results.read_bytes() == before
    rid = run_id(read_manifest(sub), "press_switch", 0, 2, "smoke", "public")
    context, first = episodes.read_records(partial_path(tmp_path / "runs", "smoke", rid))
    assert len(first) == 1 and first[0].env_seed == eval_seeds(0, 2)[0] and first[0].end == "execution_failure"
    # a fresh process: validate's reset, then episode 1's only (running episode 0 again would be a fatal third)
    assert bench(sub, tmp_path, "--episodes", "2", "--resume") == 0
    row = read_results(results).set_index("method").loc["stay_put"]
    assert row.run_id == rid and row.episodes == 2 and "seeds: public" in row.notes
    _, records = episodes.read_records(episodes.records_path(results, "smoke", rid))
    assert [r.env_seed for r in records] == eval_seeds(0, 2) and records[0] == first[0]
    assert not partial_path(tmp_path / "runs", "smoke", rid).exists()  # written, so discarded


def test_hidden_seeds_come_from_a_salt_and_their_rows_stand_apart(tmp_path, monkeypatch):
    salt = "a maintainer's secret salt"
    hidden = seed_sets.episode_seeds("press_switch", 0, 3, salt)
    assert hidden == seed_sets.episode_seeds("press_switch", 0, 3, salt)
    assert hidden != seed_sets.episode_seeds("press_switch", 0, 3, salt + "!")
    assert min(hidden) >= seed_sets.HIDDEN_SEED_BASE > max(eval_seeds(2, 1000)) and len(set(hidden)) == 3
    assert seed_sets.episode_seeds("press_switch", 0, 3, None) == eval_seeds(0, 3)
    monkeypatch.setenv(seed_sets.SALT_VARIABLE, "short")
    with pytest.raises(ValueError, match="at least 16 characters"):
        seed_sets.hidden_salt()
    sub = make_submission(tmp_path / "sub", act=DIVE)
    results = tmp_path / "lb" / "results.csv"
    monkeypatch.setenv(seed_sets.SALT_VARIABLE, salt)
    assert bench(sub, tmp_path, "--episodes", "1") == 0
    monkeypatch.delenv(seed_sets.SALT_VARIABLE)
    assert bench(sub, tmp_path, "--episodes", "1") == 0
    rows = read_results(results).set_index("method")
    assert set(rows.index) == {"stay_put", "stay_put.hidden"}
    assert rows.loc["stay_put.hidden", "notes"] == f"seeds: hidden {seed_sets.salt_id(salt)}"
    assert rows.loc["stay_put", "notes"] == "seeds: public" and salt not in results.read_text()
    _, records = episodes.read_records(episodes.records_path(results, "smoke", rows.loc["stay_put.hidden", "run_id"]))
    assert records[0].env_seed == hidden[0]
    assert "stay_put.hidden" in (tmp_path / "lb" / "LEADERBOARD.md").read_text()


def test_the_run_id_stands_for_manifest_code_weights_and_data(tmp_path):
    sub = make_submission(tmp_path / "sub")
    ids = [fingerprint(read_manifest(sub))]
    (sub / "helper.py").write_text("X = 1\n")
    ids.append(fingerprint(read_manifest(sub)))
    save_file({"scale": torch.full((1,), 2.0)}, str(sub / "weights.safetensors"))
    ids.append(fingerprint(read_manifest(sub)))
    edit_manifest(sub, description="now described")
    ids.append(fingerprint(read_manifest(sub)))
    (sub / "config.json").write_text("{}")  # data its code may read
    ids.append(fingerprint(read_manifest(sub)))
    (sub / "__pycache__").mkdir()
    (sub / "__pycache__" / "policy.cpython-311.pyc").write_bytes(b"compiled")
    assert len(set(ids)) == 5 and fingerprint(read_manifest(sub)) == ids[4]
    assert run_id(read_manifest(sub), "press_switch", 0, 1, "smoke", "public") != \
        run_id(read_manifest(sub), "press_switch", 0, 2, "smoke", "public")
