"""Per-episode record files: round trip, atomic writes, malformed files named with their line, pandas reading."""

import json

import pandas as pd
import pytest

from ota_skill.evaluation import episodes
from ota_skill.evaluation.metrics import EpisodeRecord

CONTEXT = dict(method="ours", task="press_switch", seed=0, submission=False, camera_set="active", profile="quick",
               run_id="0123456789ab")


def record(end="success", length=2, **changes) -> EpisodeRecord:
    """A valid record of `length` steps."""
    base = dict(success=end == "success", length=length, end=end, statuses=["reached"] * length,
                interacted=[True] * length, viewpoints=[(0.5, 0.1)] * length, initial_viewpoint=(0.6, 0.0),
                env_seed=10_000, targets=[(0.0, 0.0, 0.1, 1.0, 0.0, 0.0, 0.0, 1.0)] * length,
                position_errors=[0.001] * length, rotation_errors=[0.01] * length,
                rewards=[0.0] * (length - 1) + [float(end == "success")], waypoints=["above"] * length,
                target_objects=["lever"] * length, visibility=[0.5] * length)
    return EpisodeRecord(**{**base, **changes})


def test_round_trip_and_layout(tmp_path):
    path = episodes.records_path(tmp_path / "results.csv", "quick", "0123456789ab")
    assert path == tmp_path / "episodes" / "quick" / "0123456789ab.jsonl"
    recs = [record(), record(env_seed=10_001)]
    episodes.write_records(path, recs, **CONTEXT)
    context, back = episodes.read_records(path)
    assert back == recs and context == {k: v for k, v in CONTEXT.items()}
    first = json.loads(path.read_text().splitlines()[0])
    assert list(first)[:8] == list(episodes.CONTEXT) and first["episode"] == 0 and first["env_seed"] == 10_000
    assert list(tmp_path.rglob(".*.tmp")) == []


def test_pandas_reads_one_row_per_episode_and_explodes_steps(tmp_path):
    path = episodes.write_records(tmp_path / "r.jsonl", [record(), record(length=3)], **CONTEXT)
    df = pd.read_json(path, lines=True)
    assert len(df) == 2 and df.length.tolist() == [2, 3]
    steps = df.explode(["statuses", "visibility", "waypoints"])
    assert len(steps) == 5 and set(steps.statuses) == {"reached"}


@pytest.mark.parametrize("edit, message", [
    (lambda lines: lines[:1] + ["{not json"], "line 2: not JSON"),
    (lambda lines: [json.dumps({k: v for k, v in json.loads(lines[0]).items() if k != "run_id"})], "context keys"),
    (lambda lines: lines[::-1], "line 1: episode 1, expected 0"),
    (lambda lines: [lines[0], lines[1].replace('"seed": 0', '"seed": 1')], "differs from line 1"),
    (lambda lines: [lines[0], lines[1].replace('"length": 2', '"length": 3')], "line 2: EpisodeRecord: statuses"),
    (lambda lines: [lines[0].replace('"rewards"', '"reward"')] + lines[1:], "unknown keys"),
    (lambda lines: [], "no episodes"),
])
def test_malformed_files_name_the_line(tmp_path, edit, message):
    path = episodes.write_records(tmp_path / "r.jsonl", [record(), record()], **CONTEXT)
    path.write_text("".join(line + "\n" for line in edit(path.read_text().splitlines())))
    with pytest.raises(episodes.EpisodeFileError, match=message):
        episodes.read_records(path)


def test_nothing_to_write_is_refused(tmp_path):
    with pytest.raises(episodes.EpisodeFileError, match="no episodes"):
        episodes.write_records(tmp_path / "r.jsonl", [], **CONTEXT)
    assert not (tmp_path / "r.jsonl").exists()
