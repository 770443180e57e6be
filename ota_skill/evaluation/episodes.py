"""Per-episode records on disk: one JSON line per evaluation episode, beside the results they back.

``leaderboard/episodes/<profile>/<run_id>.jsonl`` holds the episodes of one results row (`records_path`):
each line is the row's context (`CONTEXT`: task, method, submission, profile, training seed, run id,
episode index, camera set) followed by every field of its `metrics.EpisodeRecord` (env seed, how it
ended, and per act step the viewpoint, gripper target, execution status, tool errors, reward, demo
waypoint, target object and its visibility). Files are written atomically (`ota_skill.utils.files`) and
validated on reading: a malformed line raises `EpisodeFileError` naming the file and the line.

Read them with pandas as well: ``pd.read_json(path, lines=True)`` gives one row per episode, and
``.explode([...per-step columns...])`` one row per act step.
"""

from __future__ import annotations

import json
from pathlib import Path

from ota_skill.evaluation.metrics import EpisodeRecord
from ota_skill.utils.files import atomic_write_text

FOLDER = "episodes"
"""Folder of the per-episode records, beside `results.csv`."""
CONTEXT: tuple[str, ...] = ("task", "method", "submission", "profile", "seed", "run_id", "episode", "camera_set")
"""Keys of a line that say which evaluation the episode belongs to (profile and run_id may be null)."""


class EpisodeFileError(ValueError):
    """A per-episode records file that does not match its layout; the message names the file and line."""


def records_path(results_csv: str | Path, profile: str, run_id: str) -> Path:
    """Where the episodes of the results row (profile, run_id) of `results_csv` live."""
    return Path(results_csv).parent / FOLDER / profile / f"{run_id}.jsonl"


def lines(records: list[EpisodeRecord], *, method: str, task: str, seed: int, submission: bool, camera_set: str,
          profile: str | None = None, run_id: str | None = None) -> list[dict]:
    """The JSON objects of one evaluation's episodes, in episode order."""
    context = dict(task=task, method=method, submission=submission, profile=profile, seed=seed, run_id=run_id)
    return [{**context, "episode": e, "camera_set": camera_set, **r.to_dict()} for e, r in enumerate(records)]


def write_records(path: str | Path, records: list[EpisodeRecord], **context) -> Path:
    """Write one evaluation's episodes to `path` (JSON lines, atomically); `context` as `lines` takes it."""
    if not records:
        raise EpisodeFileError(f"{path}: no episodes to write")
    atomic_write_text(path, "".join(json.dumps(obj) + "\n" for obj in lines(list(records), **context)))
    return Path(path)


def read_records(path: str | Path) -> tuple[dict, list[EpisodeRecord]]:
    """The context shared by a file's episodes (without `episode`) and its records, validated."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise EpisodeFileError(f"{path}: unreadable ({e})") from None
    context, records = None, []
    for i, raw in enumerate(text.splitlines(), start=1):
        where = f"{path}, line {i}"
        try:
            obj = json.loads(raw)
        except json.JSONDecodeError as e:
            raise EpisodeFileError(f"{where}: not JSON ({e}); regenerate the file by re-evaluating its run") from None
        if not isinstance(obj, dict) or (missing := [k for k in CONTEXT if k not in obj]):
            raise EpisodeFileError(f"{where}: lacks the context keys {missing if isinstance(obj, dict) else CONTEXT}")
        if obj["episode"] != i - 1:
            raise EpisodeFileError(f"{where}: episode {obj['episode']!r}, expected {i - 1} (episodes in order from 0)")
        mine = {k: obj.pop(k) for k in CONTEXT if k != "episode"}
        obj.pop("episode")
        if context is not None and mine != context:
            raise EpisodeFileError(f"{where}: context {mine} differs from line 1's {context}")
        context = mine
        try:
            records.append(EpisodeRecord.from_dict(obj))
        except ValueError as e:
            raise EpisodeFileError(f"{where}: {e}") from None
    if context is None:
        raise EpisodeFileError(f"{path}: no episodes; remove it or re-evaluate its run")
    return context, records
