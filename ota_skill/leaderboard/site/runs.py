"""The runs the site gives a page each: every project method with rows, every submission with rows or a folder;
what each observes in the filter's terms (`KINDS`), its page and the labels the tables name it by."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ota_skill.leaderboard.blocks import HIDDEN_SUFFIX, Declared, declared, is_privileged, method_camera_set
from ota_skill.leaderboard.display import method_label, present_runs
from ota_skill.names import KNOWN_METHODS
from ota_skill.submissions.manifest import MANIFEST

ACTIVE, FIXED, SIMULATOR = "active", "fixed", "simulator"
KINDS = {ACTIVE: "active camera", FIXED: "fixed cameras", SIMULATOR: "simulator state"}
"""What a row observes, as the site's filter names it: the active camera, fixed cameras (one set or the oracle's
fused views), or the simulator's state (a privileged submission, whatever its cameras)."""


@dataclass(frozen=True)
class Run:
    """A method or a submission (its public and hidden-seed rows together) and what the site says of it."""

    name: str
    """The method's name, or the submission's without `HIDDEN_SUFFIX`."""
    submission: bool
    kind: str
    """One of `KINDS`."""

    @property
    def page(self) -> str:
        """Its page, relative to the site's root."""
        return f"{'submission' if self.submission else 'method'}-{self.name}.html"

    @property
    def label(self) -> str:
        """The name the tables print (`display.method_label`)."""
        return method_label(self.name, self.submission)

    @property
    def labels(self) -> tuple[str, ...]:
        """Every label of its rows: a submission's hidden-seed rows print under their own."""
        return (self.label, method_label(self.name + HIDDEN_SUFFIX, True)) if self.submission else (self.label,)

    def rows(self, df: pd.DataFrame) -> pd.DataFrame:
        """Its rows of `df` (a submission's hidden-seed rows included)."""
        names = [self.name, self.name + HIDDEN_SUFFIX] if self.submission else [self.name]
        return df[df.method.isin(names) & (df.submission == self.submission)]


def run_kind(rows: pd.DataFrame, submission: bool, name: str, info: Declared) -> str:
    """What a run observes (`KINDS`): the simulator where it is privileged, else its camera set's kind."""
    if is_privileged(rows, info):
        return SIMULATOR
    camera = info.camera_set if submission else method_camera_set(name)
    return ACTIVE if camera == "active" else FIXED


def site_runs(df: pd.DataFrame, submissions: Path | None) -> list[Run]:
    """The project's methods with rows (`KNOWN_METHODS` order), then the submissions by name: those with rows and
    those with a folder (`submissions/<name>/submission.json`) but no rows yet."""
    names = {(m.removesuffix(HIDDEN_SUFFIX), s) for m, s in present_runs(df, KNOWN_METHODS, with_submissions=True)}
    folders = sorted(p.parent.name for p in submissions.glob(f"*/{MANIFEST}")) if submissions else []
    names |= {(n, True) for n in folders}
    own = [(m, False) for m in KNOWN_METHODS if (m, False) in names]
    out = []
    for name, sub in own + sorted(n for n in names if n[1]):
        info = declared(submissions, name) if sub else Declared()
        rows = df[df.method.isin([name, name + HIDDEN_SUFFIX]) & (df.submission == sub)]
        out.append(Run(name, sub, run_kind(rows, sub, name, info)))
    return out


def by_label(runs: list[Run]) -> dict[str, Run]:
    """Label -> run, for every label a table may print."""
    return {label: r for r in runs for label in r.labels}
