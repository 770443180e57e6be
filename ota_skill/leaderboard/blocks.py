"""What each row of a table is, and the block it sits in: the ranked learned methods, privileged submissions (they
read the simulator's state) and partial rows (fewer tasks than the table, or fewer episodes or seeds than the
profile's protocol), each block under its own budget line; what a row observes and what it trained with.

A project method's cameras come from its config in `baselines/` (read as JSON, without importing the agents); a
submission's from its manifest in `leaderboard/submissions/<name>/` where the folder is there, its privilege from
its rows' notes (`submissions.evaluation` writes it) or the manifest. An exported run (`run.json` beside the
manifest) declares the updates and demos it was trained with.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import pandas as pd

from ota_skill.leaderboard.display import present_runs
from ota_skill.leaderboard.schema import LeaderboardError
from ota_skill.names import METHODS
from ota_skill.training import profiles

RANKED, PRIVILEGED, PARTIAL = "ranked", "privileged", "partial"
"""The blocks of a table, in print order."""
BLOCK_TITLES = {
    RANKED: "Learned methods, ranked",
    PRIVILEGED: "Privileged: reads the simulator's state; not ranked",
    PARTIAL: "Partial: fewer tasks than the table, or fewer episodes or seeds than the protocol; not ranked",
}
"""Each block's heading."""
PRIVILEGED_NOTE = "privileged:"
"""How a results row's notes start the words that mark a policy reading the simulator."""
HIDDEN_SUFFIX = ".hidden"
"""Suffix of a submission's rows evaluated on the hidden seed set (`submissions.manifest.HIDDEN_SUFFIX`)."""
CAMERA_WORDS = {"active": "active camera", "front": "front camera", "overhead": "overhead camera",
                "wrist": "wrist camera", "front+wrist": "front + wrist cameras",
                "all": "front + overhead + wrist cameras"}
"""A camera set (`sim.cameras.CAMERA_SETS`) in words."""


@dataclass(frozen=True)
class Declared:
    """What a submission's folder says about it (empty where the folder is not there)."""

    camera_set: str | None = None
    privileged: bool = False
    observations: tuple[str, ...] = ()
    run: dict | None = None
    """An exported run's `run.json` (method, task, seed, profile, updates, config), or None."""


def declared(submissions: Path | None, name: str) -> Declared:
    """The manifest (and an export's `run.json`) of submission `name` under `submissions`, read as JSON."""
    folder = None if submissions is None else submissions / name.removesuffix(HIDDEN_SUFFIX)
    if folder is None or not (folder / "submission.json").is_file():
        return Declared()
    try:
        manifest = json.loads((folder / "submission.json").read_text())
        run = json.loads((folder / "run.json").read_text()) if (folder / "run.json").is_file() else None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise LeaderboardError(f"{folder}: its submission.json or run.json is not valid JSON ({e}); "
                               "`python -m ota_skill.submissions validate` names the problem") from None
    return Declared(manifest.get("camera_set", "active"), bool(manifest.get("privileged", False)),
                    tuple(manifest.get("observations", ())), run)


def method_camera_set(method: str) -> str:
    """A project method's camera set: its `baselines/<method>.json` with the `extends` chain followed; a variant
    without a file of its own is derived from `ours` (as `agents.methods.load_method` derives it)."""
    baselines = resources.files("ota_skill").joinpath("baselines")
    name, seen = method if baselines.joinpath(f"{method}.json").is_file() else "ours", []
    while name and name not in seen:
        seen.append(name)
        config = json.loads(baselines.joinpath(f"{name}.json").read_text())
        if "camera_set" in config:
            return config["camera_set"]
        name = config.get("extends")
    return "active"


def is_privileged(rows: pd.DataFrame, info: Declared) -> bool:
    """Whether a run's rows read the simulator (their notes say so, or the manifest)."""
    return info.privileged or rows.notes.str.startswith(PRIVILEGED_NOTE).any()


def observes(method: str, sub: bool, rows: pd.DataFrame, info: Declared) -> str:
    """What a row observes: its cameras (RGB-D), and a submission's declared extras or the simulator's state."""
    cameras = info.camera_set if sub else method_camera_set(method)
    text = f"{CAMERA_WORDS.get(cameras, cameras)} (RGB-D)" if cameras else "not declared"
    extras = [*info.observations, *(["simulator state"] if is_privileged(rows, info) else [])]
    return " + ".join([text, *extras])


@dataclass(frozen=True)
class Budget:
    """What a row trained and was evaluated with, each field the words of its values over the row's runs."""

    updates: str
    """E.g. `200 updates`, `updates not recorded` (a submission)."""
    demos: str
    seeds: str
    """Training seeds per task, e.g. `1 training seed per task`."""
    episodes: str
    """Evaluation episodes per seed, e.g. `10 episodes per seed`."""
    device: str

    def text(self) -> str:
        """The Budget cell: every field, joined by `·`."""
        return " · ".join((self.updates, self.demos, self.seeds, self.episodes, self.device))


def _values(values) -> str:
    """Sorted distinct values joined by `/`."""
    return "/".join(str(v) for v in sorted(set(values)))


def _count(values, noun: str, per: str = "") -> str:
    """`200 updates`, `1 training seed per task`: the values, the noun (plural unless the only value is 1)."""
    text = _values(values)
    return f"{text} {noun}{'s' * (text != '1')}{f' per {per}' if per else ''}"


def budget(rows: pd.DataFrame, sub: bool, info: Declared) -> Budget:
    """A run's budget from its rows; a submission's training is what its export declares, or not recorded."""
    seeds = _count(rows.groupby("task").seed.nunique(), "training seed", "task")
    episodes, device = _count(rows.episodes, "episode", "seed"), f"device {_values(rows.device)}"
    if not sub:
        return Budget(_count(rows.updates, "update"), _count(rows.demos, "demo"), seeds, episodes, device)
    run = info.run or {}
    if "updates" not in run:
        return Budget("updates not recorded", "demos not recorded", seeds, episodes, device)
    demos = run.get("config", {}).get("demos")
    return Budget(f"{_count([run['updates']], 'update')} (its run.json)",
                  "demos not recorded" if demos is None else _count([demos], "demo"), seeds, episodes, device)


def paper_budget() -> str:
    """The paper's budget, for its rows: the released updates and demos, its protocol's seeds and episodes."""
    released = json.loads(resources.files("ota_skill").joinpath("baselines", "ours.json").read_text())
    p = profiles.PROFILES["paper"]
    return (f"the paper's: {released['updates']} updates · {released['demos']} demos · {p.seeds} training seeds "
            f"per task · {p.episodes} episodes per seed")


def block_budget(budgets: list[Budget], profile: str, per_row: str | None = "per row (Budget column)") -> str:
    """The budget line of a block: each field's words where every row of the block has the same, else
    `<field> <per_row>` (None: every value, joined by ` / `)."""
    parts = [f"profile `{profile}`"]
    for name in ("updates", "demos", "seeds", "episodes", "device"):
        values = sorted({getattr(b, name) for b in budgets})
        parts.append(values[0] if len(values) == 1 else " / ".join(values) if per_row is None else
                     f"{name} {per_row}")
    return " · ".join(parts)


@dataclass(frozen=True)
class Entry:
    """One run of a table (a method, or a submission) with its rows and what they say about it."""

    method: str
    submission: bool
    rows: pd.DataFrame
    observes: str
    budget: Budget
    privileged: bool


def entries(df: pd.DataFrame, submissions: Path | None, methods=METHODS) -> list[Entry]:
    """The runs of `df` (`methods` in order, then submissions by name) with what they observe and their budget."""
    out = []
    for method, sub in present_runs(df, methods, with_submissions=True):
        rows = df[(df.method == method) & (df.submission == sub)]
        info = declared(submissions, method) if sub else Declared()
        out.append(Entry(method, sub, rows, observes(method, sub, rows, info), budget(rows, sub, info),
                         is_privileged(rows, info)))
    return out


def block_of(entry: Entry, complete: bool) -> str:
    """An entry's block: privileged before partial (a privileged row is never ranked, complete or not)."""
    return PRIVILEGED if entry.privileged else RANKED if complete else PARTIAL
