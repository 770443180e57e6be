"""The CSV schemas: `Column`, the columns of `results.csv` and `viewpoints.csv`, their keys and layouts."""
import math
from dataclasses import dataclass

import pandas as pd

from ota_skill.evaluation.metrics import LOOKING, METRICS
from ota_skill.leaderboard.display import SUBMISSION_MARK, markdown_table
from ota_skill.names import TASKS
from ota_skill.protocol import MAX_STEPS
from ota_skill.training import profiles

PROFILES: tuple[str, ...] = tuple(profiles.PROFILES)
"""Budget profiles of `python -m ota_skill.bench --profile`, smallest first."""


class LeaderboardError(Exception):
    """A leaderboard file or row does not match its schema."""


@dataclass(frozen=True)
class Column:
    """One CSV column: name, dtype (str, int, float, bool, date), meaning and allowed values."""

    name: str
    dtype: str
    meaning: str
    choices: tuple[str, ...] = ()
    low: float | None = None
    high: float | None = None
    nullable: bool = False
    """Empty cell allowed: "not applicable" (NaN) for float, empty text for str."""
    rule: str = ""
    """A constraint checked outside the column (stated in `allowed`)."""
    pattern: str = ""
    """Regular expression a non-empty str cell must match in full (stated in `allowed` by `rule`)."""

    @property
    def allowed(self) -> str:
        """The allowed values in words (the schema table's last column)."""
        parts = [", ".join(self.choices)] if self.choices else []
        if self.rule:
            parts.append(self.rule)
        if self.dtype == "bool":
            parts.append("True, False")
        if self.dtype == "date":
            parts.append("ISO 8601, e.g. 2025-01-27T12:00:00+00:00")
        if self.low is not None and self.high is not None:
            parts.append(f"{self.low:g}..{self.high:g}")
        elif self.low is not None:
            parts.append(f">= {self.low:g}")
        if self.dtype == "float" and not self.nullable and self.low is None:
            parts.append("finite")
        if self.nullable:
            parts.append("empty = N/A" if self.dtype == "float" else "may be empty")
        if self.dtype == "str" and not self.choices and not self.rule and not self.nullable:
            parts.append("non-empty")
        return "; ".join(parts)


def _metric_columns() -> tuple[Column, ...]:
    """The metric columns, one per `metrics.METRICS`, with their ranges."""
    spec = {
        "sr": ("success rate (mean of `metrics.episode_values('sr')`)", 0, 1, False),
        "el": (f"episode length, a failure counts {MAX_STEPS} (mean of `metrics.episode_values('el')`)", 1, MAX_STEPS,
               False),
        "ef": ("execution-failure rate (mean of `metrics.episode_values('ef')`)", 0, 1, False),
        "to": ("timeout rate (mean of `metrics.episode_values('to')`)", 0, 1, False),
        "fi": ("steps to first interaction (mean of `metrics.episode_values('fi')`)", 1, MAX_STEPS, False),
        "ni": ("non-interactive steps per episode (mean of `metrics.episode_values('ni')`)", 0, MAX_STEPS, False),
        "assig": ("ASSIG, bits per ROI voxel (`metrics.assig`)", None, None, True),
        "assig_max": ("largest per-episode ASSIG term (`metrics.assig_max`)", None, None, True),
        "aiig": ("AIIG, bits per ROI voxel (`metrics.aiig`)", None, None, True),
        "aiig_max": ("largest per-episode AIIG term (`metrics.aiig_max`)", None, None, True),
    }
    assert tuple(spec) == METRICS, "a metric of metrics.METRICS has no leaderboard column"
    return tuple(Column(m, "float", text, low=lo, high=hi, nullable=n) for m, (text, lo, hi, n) in spec.items())


def _looking_columns() -> tuple[Column, ...]:
    """The columns of `metrics.LOOKING`: empty in rows written before they existed (schemas 1 and 2)."""
    spec = {
        "travel": ("camera travel per episode, degrees of arc on the viewpoint sphere (`metrics.camera_travel`)",
                   0, None),
        "views": ("views per episode, one per act step taken (`metrics.views`)", 1, MAX_STEPS),
        "views_per_success": ("views over successes (`metrics.views_per_success`)", 1, None),
        "visibility": ("mean share of the target's pixels in the view an act step was chosen from "
                       "(`metrics.target_visibility`)", 0, 1),
    }
    assert tuple(spec) == LOOKING, "a metric of metrics.LOOKING has no leaderboard column"
    return tuple(Column(m, "float", text, low=lo, high=hi, nullable=True, rule="empty in rows of schemas 1-2")
                 for m, (text, lo, hi) in spec.items())


FIT: tuple[str, ...] = ("fit_train", "fit_heldout")
"""The fit columns (schema 4): how the NBP layer fits the run's training demos and held-out demos."""
ON_TRAINING: tuple[str, ...] = ("fit_rotation_deg", "fit_gripper", "train_scenes_sr")
"""The columns of schema 5, how the run does on what it trained on: the NBP layer's rotation and gripper on its
training demos, and the closed-loop SR on their scenes."""
LOGGED_FIT: tuple[str, ...] = FIT + ("fit_rotation_deg", "fit_gripper")
"""The columns read from a run's fit metrics row (`training.fit.logged_fit`)."""
_FIT_RULE = "of a profile without fit scores (`Profile.fit_heldout` 0) and of a submission"


def _fit_columns() -> tuple[Column, ...]:
    """The `FIT` columns: empty where the run scored no fit (schemas 1-3, a profile without fit scores, a
    submission)."""
    part = {"fit_train": "its own training demos", "fit_heldout": "held-out demos (the seeds after the training ones)"}
    return tuple(Column(name, "float", f"share of the NBP layer's greedy keyframe targets within one voxel of the "
                        f"demo's on {text}, at this row's updates (`training.fit.fit_scores`)", low=0, high=1,
                        nullable=True, rule=f"empty in rows of schemas 1-3, {_FIT_RULE}")
                 for name, text in part.items())


def _on_training_columns() -> tuple[Column, ...]:
    """The `ON_TRAINING` columns: empty in rows of schemas 1-4 and where the run measured none."""
    return (
        Column("fit_rotation_deg", "float", "mean angle (deg) between the NBP layer's greedy rotation and the demo "
               "keyframe's on the run's own training demos, at this row's updates (`training.fit.fit_scores`: "
               "`fit/train/nbp/rotation_error_deg`)", low=0, high=180, nullable=True,
               rule=f"empty in rows of schemas 1-4, {_FIT_RULE}"),
        Column("fit_gripper", "float", "share of the run's training keyframes whose gripper bin the NBP layer gets "
               "right, at this row's updates (`training.fit.fit_scores`: `fit/train/nbp/gripper`)", low=0, high=1,
               nullable=True, rule=f"empty in rows of schemas 1-4, {_FIT_RULE}"),
        Column("train_scenes_sr", "float", "success rate of closed-loop episodes on the scenes of the run's first "
               "`Profile.train_scenes` training demos (env seeds 0 .. N-1, not the protocol's evaluation seeds), at "
               "this row's updates (`benchmark.grid.train_scenes_sr`)", low=0, high=1, nullable=True,
               rule="empty in rows of schemas 1-4, of a profile without them (`Profile.train_scenes` 0) and of a "
                    "submission"),
    )


_KEY_COLUMNS = (
    Column("method", "str", "method (display names: `names.paper_name`)",
           rule="one of `names.KNOWN_METHODS`; a submission: its own name of letters, digits, `_.-`"),
    Column("task", "str", "task", TASKS),
    Column("seed", "int", "seed index (training and evaluation)", low=0),
    Column("profile", "str", "budget profile", PROFILES),
    Column("submission", "bool", f"a community submission (marked {SUBMISSION_MARK} in the tables)"),
)

RESULTS_SCHEMA: tuple[Column, ...] = _KEY_COLUMNS + (
    Column("episodes", "int", "evaluation episodes behind the metrics", low=1),
    *_metric_columns(),
    *_looking_columns(),
    *_fit_columns(),
    *_on_training_columns(),
    Column("updates", "int", "training updates (gradient steps) of the weights evaluated; part of the key, so a run's "
                             "checkpoints have rows of their own (0: a submission, whose training is not recorded)",
           low=0),
    Column("demos", "int", "demonstrations per task used in training", low=0),
    Column("device", "str", "where it ran, e.g. `cpu` or `cuda (NVIDIA H100)`"),
    Column("package_version", "str", "`ota_skill.__version__`"),
    Column("git_commit", "str", "commit of the code loaded by the run, `+dirty` with uncommitted changes "
                                "(`unknown` outside git)"),
    Column("date", "date", "when the evaluation finished"),
    Column("run_id", "str", "id of the run, linking the row to its logs and checkpoints"),
    Column("code_version", "str", "`<training>.<evaluation>` code versions (`ota_skill.versions`; the first is also "
           "in the run directory's config.json); a submission: `<evaluation>`", nullable=True,
           rule="12 hex digits, `.`, 12 hex digits (a submission: 12 hex digits); empty in rows of schema 1",
           pattern=r"([0-9a-f]{12}\.)?[0-9a-f]{12}"),
    Column("notes", "str", "free text", nullable=True),
)
"""Columns of `results.csv`, in file order."""

RESULTS_SCHEMA_VERSION = 5
"""Layout of `results.csv`: 1 = before `code_version`, 2 = before the `metrics.LOOKING` columns, 3 = before the
`FIT` columns, 4 = before the `ON_TRAINING` columns, 5 = now."""

RESULTS_LAYOUTS: dict[int, tuple[str, ...]] = {
    1: tuple(c.name for c in RESULTS_SCHEMA
             if c.name != "code_version" and c.name not in LOOKING + FIT + ON_TRAINING),
    2: tuple(c.name for c in RESULTS_SCHEMA if c.name not in LOOKING + FIT + ON_TRAINING),
    3: tuple(c.name for c in RESULTS_SCHEMA if c.name not in FIT + ON_TRAINING),
    4: tuple(c.name for c in RESULTS_SCHEMA if c.name not in ON_TRAINING),
    RESULTS_SCHEMA_VERSION: tuple(c.name for c in RESULTS_SCHEMA),
}
"""Header of each `results.csv` schema version that is still read."""

RUN_KEY: tuple[str, ...] = tuple(c.name for c in _KEY_COLUMNS)
"""What identifies a training run (method, task, seed, profile, submission); `viewpoints.csv`'s rows of a run are
replaced together by it."""

RESULTS_KEY: tuple[str, ...] = RUN_KEY + ("updates",)
"""What identifies a row of `results.csv`: a run evaluated at an update count (its end of training, or one of its
checkpoints); a rerun with the same key replaces the row. Files written before `updates` joined the key have one
row per run, so they read unchanged."""

VIEWPOINTS_SCHEMA: tuple[Column, ...] = _KEY_COLUMNS + (
    Column("episode", "int", "evaluation episode index", low=0),
    Column("step", "int", "act step within the episode", low=0, high=MAX_STEPS - 1),
    Column("theta", "float", "camera polar angle from the vertical, radians", low=0, high=math.pi / 2),
    Column("phi", "float", "camera azimuth, radians", low=-math.pi, high=math.pi),
    Column("success", "bool", "the episode succeeded (the paper plots successful episodes)"),
)
"""Columns of `viewpoints.csv`, in file order; unique per `RUN_KEY` + (episode, step): the viewpoints of a run's
evaluation at the end of its training (its row in Tables I-III), not of its checkpoints."""

VIEWPOINTS_UNIQUE: tuple[str, ...] = RUN_KEY + ("episode", "step")
"""What identifies a row of `viewpoints.csv`."""


def schema_markdown(schema: tuple[Column, ...]) -> str:
    """The schema as a markdown table: column, dtype, meaning, allowed values."""
    return markdown_table(pd.DataFrame([(f"`{c.name}`", c.dtype, c.meaning, c.allowed) for c in schema],
                                       columns=["column", "dtype", "meaning", "allowed values"]))
